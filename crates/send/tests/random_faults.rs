//! Random fault schedules against the emulated Marlin: whatever goes wrong
//! on the wire, the printer executes exactly the program, in order.

use gcz_send::emulator::{EmuConfig, Emulator, Fault};
use gcz_send::{clean_line, lines_from_reader, send, Config, Program, Quiet, StartAt};
use proptest::prelude::*;
use std::io::Cursor;
use std::time::Duration;

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        (1u64..45, 1u32..3).prop_map(|(n, times)| Fault::Corrupt { n, times }),
        (1u64..45, 1u32..3).prop_map(|(n, times)| Fault::Lose { n, times }),
        (1u64..45).prop_map(|n| Fault::DropOk { n }),
        (1u64..45).prop_map(|n| Fault::GarbleOk { n }),
        (1u64..45).prop_map(|n| Fault::GarbleResend { n }),
        (1u64..45, 1u32..6).prop_map(|(n, count)| Fault::Busy {
            n,
            count,
            interval: Duration::from_millis(40)
        }),
    ]
}

proptest! {
    // GCZ_SEND_FAULT_CASES=500 for a longer hunt.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("GCZ_SEND_FAULT_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(12),
        ..ProptestConfig::default()
    })]
    #[test]
    fn exact_under_random_faults(
        faults in proptest::collection::vec(fault(), 0..5),
        ok_after_resend in any::<bool>(),
        advanced_ok in any::<bool>(),
        pipeline in any::<bool>(),
        meatpack in any::<bool>(),
        no_spaces in any::<bool>(),
        // Marlin's NO_TIMEOUTS: `wait` after this long idle, or never.
        idle_wait_ms in proptest::option::of(20u64..200),
    ) {
        let mut text = String::from("G28 ; home\nM83\n");
        for i in 0..42 {
            text.push_str(&format!("G1 X{i}.5 Y{} E0.0{} F1500\n", (i * 3) % 50, i % 10));
        }
        let want: Vec<String> = text
            .lines()
            .filter_map(|l| clean_line(l.as_bytes()))
            .map(|v| String::from_utf8(v).unwrap())
            // MeatPack's no-spaces mode: moves go without spaces.
            .map(|l| if meatpack && no_spaces && l.starts_with("G1 ") { l.replace(' ', "") } else { l })
            .collect();
        let emu = EmuConfig {
            ok_after_resend,
            advanced_ok,
            meatpack,
            exec_time: Duration::from_micros(200),
            idle_wait: idle_wait_ms.map(Duration::from_millis),
            faults,
            ..EmuConfig::default()
        };
        let cfg = Config {
            pipeline,
            meatpack,
            meatpack_no_spaces: no_spaces,
            timeout: Duration::from_millis(150),
            max_timeouts: 8,
            ..Config::fast()
        };
        let (printer, port) = Emulator::spawn(emu).unwrap();
        let program = Program::new(lines_from_reader(Cursor::new(text.into_bytes())), StartAt::Beginning);
        let r = send(cfg, port, program, Default::default(), &mut Quiet);
        let log = printer.finish();
        let r = r.map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mut got = log.program();
        if r.confirmed {
            let last = got.pop();
            prop_assert_eq!(last.map(|x| x.1), Some("M105".to_string()));
        }
        let numbers: Vec<u64> = got.iter().map(|x| x.0).collect();
        let texts: Vec<String> = got.into_iter().map(|x| x.1).collect();
        prop_assert_eq!(texts, want.clone());
        prop_assert_eq!(numbers, (1..=want.len() as u64).collect::<Vec<_>>());
        prop_assert_eq!(log.rx_overflow, 0);
    }
}
