//! MeatPack: the 4-bit packing of G-code that Marlin (`MEATPACK_ON_SERIAL_PORT_1`)
//! and Prusa firmware decode on the serial port.
//!
//! The 15 most common G-code characters (`0`-`9`, `.`, space, newline, `G`,
//! `X`) get a 4-bit code; two of them fill one byte, low nibble first. The
//! code `0b1111` in a nibble means "this character follows as a full byte".
//! When both nibbles are `0b1111` (the byte `0xFF`) two full bytes follow.
//! Two `0xFF` bytes in a row are a control signal: the next byte is a command
//! ([`CMD_ENABLE`], [`CMD_DISABLE`], ...), answered by the firmware with a
//! state report such as `[MP] PV01 ON ESP`. In "no spaces" mode the space's
//! code stands for `E` instead, and the host must send lines without spaces.
//!
//! [`pack_line`] is the host side; [`Unpacker`] is Marlin's
//! `MeatPack::handle_rx_char` state machine (used by the emulator, and
//! tested against the packer). The table, the pair packing and the
//! byte-level decoder are gcz-bgcode's (`gcz_bgcode::meatpack`), which
//! bgcode's MeatPack block encoding shares.

use gcz_bgcode::meatpack::{code, pack_pair, Unpack};
pub use gcz_bgcode::meatpack::{
    command, CMD_DISABLE, CMD_ENABLE, CMD_NO_SPACES_OFF, CMD_NO_SPACES_ON, CMD_QUERY, CMD_RESET,
    SIGNAL,
};

/// Why a line cannot be packed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PackError {
    /// A `0xFF` byte could form the command signal with its neighbour.
    #[error("the line holds a 0xFF byte, which MeatPack cannot carry")]
    FfByte,
}

/// Packs one line (without its newline; the newline is added) for a
/// firmware with MeatPack on. `no_spaces` must match the firmware's mode;
/// in that mode `E` takes the space's 4-bit code and a space (best removed
/// by the host where the firmware does not need it) costs a full byte.
///
/// ```
/// use gcz_send::meatpack::{pack_line, Unpacker, command, CMD_ENABLE};
/// let mut u = Unpacker::default();
/// let mut out = Vec::new();
/// for b in command(CMD_ENABLE).into_iter().chain(pack_line(b"G1 X10.5", false).unwrap()) {
///     u.push(b, &mut out);
/// }
/// assert_eq!(out, b"G1 X10.5\n");
/// assert!(pack_line(b"G1 X10.5", false).unwrap().len() < 9);
/// ```
pub fn pack_line(line: &[u8], no_spaces: bool) -> Result<Vec<u8>, PackError> {
    if line.contains(&0xFF) {
        return Err(PackError::FfByte);
    }
    let mut chars = Vec::with_capacity(line.len() + 2);
    chars.extend_from_slice(line);
    chars.push(b'\n');
    if chars.len() % 2 == 1 {
        // The decoder drops the character paired after a packed newline.
        chars.push(b'\n');
    }
    let mut out = Vec::with_capacity(chars.len());
    for pair in chars.chunks_exact(2) {
        let (a, b) = (pair[0], pair[1]);
        pack_pair(a, code(a, no_spaces), b, code(b, no_spaces), &mut out);
    }
    Ok(out)
}

/// The firmware's MeatPack decoder (a port of Marlin's `meatpack.cpp`):
/// bytes in, G-code bytes out, commands handled in band.
#[derive(Debug, Clone, Default)]
pub struct Unpacker {
    state: Unpack,
    reports: Vec<String>,
}

impl Unpacker {
    /// Whether packing is on.
    pub fn active(&self) -> bool {
        self.state.active
    }

    /// Whether no-spaces mode is on.
    pub fn no_spaces(&self) -> bool {
        self.state.no_spaces
    }

    /// State reports produced by commands since the last call, as the
    /// firmware prints them (`[MP] PV01 ON ESP`).
    pub fn take_reports(&mut self) -> Vec<String> {
        std::mem::take(&mut self.reports)
    }

    fn handle_command(&mut self, c: u8) {
        let s = &mut self.state;
        match c {
            CMD_ENABLE => s.active = true,
            CMD_DISABLE => s.active = false,
            CMD_RESET => s.reset(),
            CMD_NO_SPACES_ON => s.no_spaces = true,
            CMD_NO_SPACES_OFF => s.no_spaces = false,
            _ => {}
        }
        self.reports.push(format!(
            "[MP] PV01 {} {}",
            if s.active { "ON" } else { "OFF" },
            if s.no_spaces { "NSP" } else { "ESP" }
        ));
    }

    /// Feeds one received byte; decoded bytes are appended to `out`.
    pub fn push(&mut self, c: u8, out: &mut Vec<u8>) {
        if let Some(cmd) = self.state.push(c, out) {
            self.handle_command(cmd);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unpack(bytes: &[u8], u: &mut Unpacker) -> Vec<u8> {
        let mut out = Vec::new();
        for &b in bytes {
            u.push(b, &mut out);
        }
        out
    }

    #[test]
    fn by_hand() {
        // "G1\n" + pad: 'G'=13,'1'=1 -> 0x1D ; '\n'=12,'\n'=12 -> 0xCC
        assert_eq!(pack_line(b"G1", false).unwrap(), vec![0x1D, 0xCC]);
        // "M1\n" -> 'M' literal first, '1' packed: 0x1F then 'M'; '\n' + pad 0xCC
        assert_eq!(pack_line(b"M1", false).unwrap(), vec![0x1F, b'M', 0xCC]);
        // "MZ" -> both literal: 0xFF 'M' 'Z', then "\n\n"
        assert_eq!(
            pack_line(b"MZ", false).unwrap(),
            vec![0xFF, b'M', b'Z', 0xCC]
        );
        let mut u = Unpacker::default();
        assert_eq!(unpack(&command(CMD_ENABLE), &mut u), b"");
        assert_eq!(u.take_reports(), vec!["[MP] PV01 ON ESP".to_string()]);
        assert_eq!(unpack(&[0x1F, b'M', 0xCC], &mut u), b"M1\n");
        assert_eq!(unpack(&[0xFF, b'M', b'Z', 0xCC], &mut u), b"MZ\n");
        assert_eq!(unpack(&command(CMD_DISABLE), &mut u), b"");
        assert_eq!(unpack(b"G1\n", &mut u), b"G1\n");
    }

    #[test]
    fn no_spaces_mode() {
        let mut u = Unpacker::default();
        unpack(&command(CMD_ENABLE), &mut u);
        unpack(&command(CMD_NO_SPACES_ON), &mut u);
        assert_eq!(
            u.take_reports().last().map(String::as_str),
            Some("[MP] PV01 ON NSP")
        );
        let p = pack_line(b"G1X1E2.5", true).unwrap();
        assert_eq!(unpack(&p, &mut u), b"G1X1E2.5\n");
        // A space still gets through, as a full byte.
        let p = pack_line(b"M117 a b", true).unwrap();
        assert_eq!(unpack(&p, &mut u), b"M117 a b\n");
    }

    proptest! {
        #[test]
        fn pack_unpack_round_trip(
            lines in proptest::collection::vec(
                proptest::collection::vec(prop_oneof![
                    8 => proptest::sample::select(b"0123456789. GXEYFMZ-;".to_vec()),
                    1 => 0u8..0xFF,
                ], 0..60), 1..20),
            no_spaces in any::<bool>())
        {
            let mut u = Unpacker::default();
            let mut wire = command(CMD_ENABLE).to_vec();
            if no_spaces { wire.extend(command(CMD_NO_SPACES_ON)); }
            let mut expect = Vec::new();
            for l in &lines {
                let l: Vec<u8> = l.iter().copied().filter(|&c| c != b'\n').collect();
                wire.extend(pack_line(&l, no_spaces).unwrap());
                expect.extend_from_slice(&l);
                expect.push(b'\n');
            }
            prop_assert_eq!(unpack(&wire, &mut u), expect);
            // Packed G-code made of table characters is about half the size.
        }
    }
}
