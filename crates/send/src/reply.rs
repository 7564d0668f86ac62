//! Classifying the lines a RepRap/Marlin firmware sends back.

/// What one line from the printer means to the host.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// `ok`, possibly with ADVANCED_OK counts (`ok N42 P15 B3`) and/or a
    /// temperature report (`ok T:20.0 /0.0 B:20.0 /0.0 @:0 B@:0`).
    Ok {
        /// `N<line>`: the line number the ok belongs to (ADVANCED_OK).
        line: Option<u64>,
        /// `P<n>`: free planner slots (ADVANCED_OK).
        planner: Option<u32>,
        /// `B<n>`: free command-buffer slots (ADVANCED_OK).
        buffer: Option<u32>,
        /// The ok carries a temperature report.
        temperature: bool,
    },
    /// `Resend: N`, `Resend:N` or `rs N`: the firmware wants line N again.
    Resend(u64),
    /// `echo:busy: processing` (or `paused for user` / `paused for input`):
    /// the firmware is alive but still working on a command.
    Busy,
    /// `wait`: the firmware's queue is empty and it is waiting for input.
    Wait,
    /// `start`: the firmware (re)booted.
    Start,
    /// A temperature report without `ok` (auto-report or the heat-up loop of
    /// M109/M190). `waiting` is set for the heat-up form (`W:`).
    Temperature { waiting: bool },
    /// `Error:...` about the line transport (wrong line number, checksum,
    /// missing checksum/line number): a `Resend` follows, nothing is fatal.
    LineError(String),
    /// Any other `Error:` (or `!!`), e.g. `Error:Printer halted. kill() called!`
    /// or thermal runaway: the print must stop.
    FatalError(String),
    /// MeatPack state report: `[MP] PV01 ON ESP`.
    MeatPack { on: bool, no_spaces: bool },
    /// Anything else (`echo:...`, banners, `//action:` ...).
    Other(String),
}

fn parse_u64(s: &str) -> Option<u64> {
    let digits: &str = &s[..s.bytes().take_while(u8::is_ascii_digit).count()];
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    digits.parse().ok()
}

/// The error texts after which Marlin, Prusa, Repetier and Smoothie request a
/// resend; they are about the transport, not fatal.
const LINE_ERRORS: &[&str] = &[
    "line number is not last line number",
    "checksum mismatch",
    "no checksum with line number",
    "no line number with checksum",
    "missing checksum",
    "wrong checksum",
    "expected line",
    "format error",
    "line number",
    "checksum",
];

/// Classifies one line received from the printer (without its line end).
/// Never fails: unknown lines are [`Reply::Other`].
///
/// ```
/// use gcz_send::{parse_reply, Reply};
/// assert_eq!(parse_reply(b"Resend: 42"), Reply::Resend(42));
/// assert!(matches!(parse_reply(b"ok T:20.0 /0.0 B:21.0 /0.0 @:0"), Reply::Ok { temperature: true, .. }));
/// assert!(matches!(parse_reply(b" T:20.0 /0.0 B:21.0 /0.0"), Reply::Temperature { waiting: false }));
/// ```
pub fn parse_reply(raw: &[u8]) -> Reply {
    let text = String::from_utf8_lossy(raw);
    let t = text.trim_matches(|c: char| c.is_whitespace() || c == '\0');
    let lower = t.to_ascii_lowercase();

    if lower == "ok" || lower.starts_with("ok ") || lower.starts_with("ok:") {
        let mut line = None;
        let mut planner = None;
        let mut buffer = None;
        let mut temperature = false;
        for tok in t[2..].split_whitespace() {
            let mut chars = tok.chars();
            let Some(key) = chars.next() else { continue };
            let rest = chars.as_str();
            if rest.starts_with(':') || tok.contains(':') {
                if matches!(key, 'T' | 'B' | 'C') && tok.contains(':') {
                    temperature = true;
                }
                continue;
            }
            match key {
                'N' => line = line.or(parse_u64(rest)),
                'P' => planner = planner.or(parse_u64(rest).map(|v| v.min(u32::MAX as u64) as u32)),
                'B' => buffer = buffer.or(parse_u64(rest).map(|v| v.min(u32::MAX as u64) as u32)),
                _ => {}
            }
        }
        return Reply::Ok {
            line,
            planner,
            buffer,
            temperature,
        };
    }
    if let Some(rest) = lower
        .strip_prefix("resend:")
        .or_else(|| lower.strip_prefix("resend"))
        .or_else(|| lower.strip_prefix("rs:"))
        .or_else(|| lower.strip_prefix("rs "))
    {
        let rest = rest.trim_start_matches([' ', ':', 'n']);
        if let Some(n) = parse_u64(rest) {
            return Reply::Resend(n);
        }
        return Reply::Other(t.to_string());
    }
    if lower.starts_with("echo:busy:") || lower.starts_with("busy:") {
        return Reply::Busy;
    }
    if lower == "wait" {
        return Reply::Wait;
    }
    if lower == "start" {
        return Reply::Start;
    }
    if let Some(rest) = lower
        .strip_prefix("error:")
        .or_else(|| lower.strip_prefix("error "))
    {
        let rest = rest.trim_start();
        if LINE_ERRORS.iter().any(|e| rest.starts_with(e)) {
            return Reply::LineError(t.to_string());
        }
        return Reply::FatalError(t.to_string());
    }
    if lower.starts_with("!!") {
        return Reply::FatalError(t.to_string());
    }
    if let Some(rest) = t.strip_prefix("[MP]") {
        let words: Vec<&str> = rest.split_whitespace().collect();
        let on = words.iter().any(|w| w.eq_ignore_ascii_case("on"));
        let no_spaces = words.iter().any(|w| w.eq_ignore_ascii_case("nsp"));
        return Reply::MeatPack { on, no_spaces };
    }
    if is_temperature(t) {
        return Reply::Temperature {
            waiting: t.contains(" W:") || t.contains("\tW:"),
        };
    }
    Reply::Other(t.to_string())
}

/// `T:20.0 /0.0 ...`, `T0:...`, `B:...` with a number after the colon.
fn is_temperature(t: &str) -> bool {
    let b = t.as_bytes();
    let key_len = if b.first() == Some(&b'T') {
        1 + b[1..].iter().take_while(|c| c.is_ascii_digit()).count()
    } else if b.first() == Some(&b'B') {
        1
    } else {
        return false;
    };
    b.get(key_len) == Some(&b':')
        && b.get(key_len + 1)
            .is_some_and(|c| c.is_ascii_digit() || *c == b'-' || *c == b' ')
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ok(
        line: Option<u64>,
        planner: Option<u32>,
        buffer: Option<u32>,
        temperature: bool,
    ) -> Reply {
        Reply::Ok {
            line,
            planner,
            buffer,
            temperature,
        }
    }

    #[test]
    fn oks() {
        assert_eq!(parse_reply(b"ok"), ok(None, None, None, false));
        assert_eq!(parse_reply(b"ok\r"), ok(None, None, None, false));
        assert_eq!(
            parse_reply(b"ok N42 P15 B3"),
            ok(Some(42), Some(15), Some(3), false)
        );
        assert_eq!(
            parse_reply(b"ok P15 B3"),
            ok(None, Some(15), Some(3), false)
        );
        assert_eq!(
            parse_reply(b"ok T:20.00 /0.00 B:19.80 /0.00 @:0 B@:0"),
            ok(None, None, None, true)
        );
        assert_eq!(parse_reply(b"okay"), Reply::Other("okay".into()));
    }

    #[test]
    fn resends() {
        assert_eq!(parse_reply(b"Resend: 42"), Reply::Resend(42));
        assert_eq!(parse_reply(b"Resend:42"), Reply::Resend(42));
        assert_eq!(parse_reply(b"rs 7"), Reply::Resend(7));
        assert_eq!(parse_reply(b"rs N7"), Reply::Resend(7));
        assert_eq!(parse_reply(b"Resend: x"), Reply::Other("Resend: x".into()));
    }

    #[test]
    fn errors() {
        assert!(matches!(
            parse_reply(b"Error:Line Number is not Last Line Number+1, Last Line: 41"),
            Reply::LineError(_)
        ));
        assert!(matches!(
            parse_reply(b"Error:checksum mismatch, Last Line: 41"),
            Reply::LineError(_)
        ));
        assert!(matches!(
            parse_reply(b"Error:No Checksum with line number, Last Line: 3"),
            Reply::LineError(_)
        ));
        assert!(matches!(
            parse_reply(b"Error:Printer halted. kill() called!"),
            Reply::FatalError(_)
        ));
        assert!(matches!(
            parse_reply(b"Error:Thermal Runaway, system stopped! Heater_ID: 0"),
            Reply::FatalError(_)
        ));
        assert!(matches!(parse_reply(b"!! Shutdown"), Reply::FatalError(_)));
    }

    #[test]
    fn others() {
        assert_eq!(parse_reply(b"echo:busy: processing"), Reply::Busy);
        assert_eq!(parse_reply(b"echo:busy: paused for user"), Reply::Busy);
        assert_eq!(parse_reply(b"wait"), Reply::Wait);
        assert_eq!(parse_reply(b"start"), Reply::Start);
        assert_eq!(
            parse_reply(b"[MP] PV01 ON ESP"),
            Reply::MeatPack {
                on: true,
                no_spaces: false
            }
        );
        assert_eq!(
            parse_reply(b"[MP] PV01 OFF NSP"),
            Reply::MeatPack {
                on: false,
                no_spaces: true
            }
        );
        assert_eq!(
            parse_reply(b" T:20.00 /0.00 B:19.80 /0.00 @:0 B@:0"),
            Reply::Temperature { waiting: false }
        );
        assert_eq!(
            parse_reply(b"T:180.2 E:0 W:?"),
            Reply::Temperature { waiting: true }
        );
        assert_eq!(
            parse_reply(b"T0:20.0 /0.0"),
            Reply::Temperature { waiting: false }
        );
        assert!(matches!(
            parse_reply(b"echo:Unknown command: \"X\""),
            Reply::Other(_)
        ));
        assert!(matches!(parse_reply(b"Tmc ready"), Reply::Other(_)));
    }

    proptest! {
        #[test]
        fn never_panics(raw in proptest::collection::vec(any::<u8>(), 0..120)) {
            let _ = parse_reply(&raw);
        }
        #[test]
        fn resend_numbers_round_trip(n in 0u64..1_000_000_000) {
            prop_assert_eq!(parse_reply(format!("Resend: {n}").as_bytes()), Reply::Resend(n));
            prop_assert_eq!(parse_reply(format!("rs {n}").as_bytes()), Reply::Resend(n));
            let okn = parse_reply(format!("ok N{n} P1 B2").as_bytes());
            prop_assert_eq!(okn, Reply::Ok { line: Some(n), planner: Some(1), buffer: Some(2), temperature: false });
        }
    }
}
