//! ScienceMode2, the serial protocol of HASOMED's RehaStim 2 stimulator, for its channel
//! list mode: the packets the host sends and the answers the device sends, in plain Rust
//! (no I/O here; `fmu-stimulator` owns the serial line).
//!
//! A packet is `F0 81 <checksum> 81 <length> <payload> 0F`: the payload is the packet
//! number and the command, then the command's data; the checksum is CRC-8 (polynomial
//! 0x07, initial 0) over the payload as sent, the length the payload's length as sent.
//! A byte equal to one of the reserved bytes (F0, 0F, 81, 55, 0A) is sent as 81 followed
//! by the byte XOR 0x55; the checksum and the length are always sent that way.
//!
//! The packets are byte for byte what pysciencemode (PyPI, the PC side used with real
//! devices) builds for the same command, which the tests check over thousands of random
//! settings, including pysciencemode's treatment of the packet number and command: a
//! reserved value there is replaced by its XOR with 0x55 in place, with no 81 before it.
//! A decoder that follows the protocol (81 then XOR) reads pysciencemode's packets alike
//! for every packet number but the five reserved ones (which read as their XOR with
//! 0x55 there, as in pysciencemode's own reading of the header).

/// Framing bytes.
pub const START: u8 = 0xF0;
pub const STOP: u8 = 0x0F;
pub const STUFFING: u8 = 0x81;
pub const STUFFING_KEY: u8 = 0x55;
/// The bytes that are stuffed wherever they occur.
pub const RESERVED: [u8; 5] = [0xF0, 0x0F, 0x81, 0x55, 0x0A];
/// The serial line: 460,800 baud, 8 data bits, even parity, 1 stop bit.
pub const BAUD_RATE: u32 = 460_800;
/// The device's limits (ScienceMode2, channel list mode).
pub const MAX_CURRENT_MA: u8 = 130;
pub const MAX_PULSE_WIDTH_US: u16 = 500;
/// Pulses shorter than this are delivered as this long by the device.
pub const MIN_PULSE_WIDTH_US: u16 = 20;
pub const MIN_MAIN_INTERVAL_MS: f64 = 8.0;
pub const MAX_MAIN_INTERVAL_MS: f64 = 1025.0;

/// The commands of ScienceMode2 this crate speaks (the MOTOmed's are left out).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Command {
    Init = 1,
    InitAck = 2,
    UnknownCommand = 3,
    Watchdog = 4,
    GetStimulationMode = 10,
    GetStimulationModeAck = 11,
    InitChannelListMode = 30,
    InitChannelListModeAck = 31,
    StartChannelListMode = 32,
    StartChannelListModeAck = 33,
    StopChannelListMode = 34,
    StopChannelListModeAck = 35,
    SinglePulse = 36,
    SinglePulseAck = 37,
    StimulationError = 38,
}

impl Command {
    pub fn from_byte(b: u8) -> Option<Command> {
        use Command::*;
        Some(match b {
            1 => Init,
            2 => InitAck,
            3 => UnknownCommand,
            4 => Watchdog,
            10 => GetStimulationMode,
            11 => GetStimulationModeAck,
            30 => InitChannelListMode,
            31 => InitChannelListModeAck,
            32 => StartChannelListMode,
            33 => StartChannelListModeAck,
            34 => StopChannelListMode,
            35 => StopChannelListModeAck,
            36 => SinglePulse,
            37 => SinglePulseAck,
            38 => StimulationError,
            _ => return None,
        })
    }
}

/// CRC-8/SMBUS: polynomial 0x07, initial value 0, no reflection, no final XOR.
pub fn crc8(bytes: &[u8]) -> u8 {
    let mut crc = 0u8;
    for &b in bytes {
        crc ^= b;
        for _ in 0..8 {
            crc = if crc & 0x80 != 0 {
                (crc << 1) ^ 0x07
            } else {
                crc << 1
            };
        }
    }
    crc
}

fn stuffed(b: u8) -> u8 {
    b ^ STUFFING_KEY
}

/// A header byte (the packet number, the command) as [`packet`] sends it and a device
/// reads it: a reserved value goes out XORed with 0x55 in place (pysciencemode's form),
/// and is read (and a number echoed) so.
pub fn number_as_sent(number: u8) -> u8 {
    if RESERVED.contains(&number) {
        stuffed(number)
    } else {
        number
    }
}

/// A packet from the host: `number` (0-255, incremented by the sender per packet),
/// the command and its data.
pub fn packet(number: u8, command: Command, data: &[u8]) -> Vec<u8> {
    let mut payload = Vec::with_capacity(2 + 2 * data.len());
    // the header in pysciencemode's form: a reserved byte XORed in place
    for b in [number, command as u8] {
        payload.push(number_as_sent(b));
    }
    for &b in data {
        push_stuffed(&mut payload, b);
    }
    framed(&payload)
}

/// `b` onto a payload as the protocol stuffs it: a reserved byte as 81, then b XOR 0x55.
fn push_stuffed(payload: &mut Vec<u8>, b: u8) {
    if RESERVED.contains(&b) {
        payload.push(STUFFING);
        payload.push(stuffed(b));
    } else {
        payload.push(b);
    }
}

/// A payload (as sent) in its frame: start, checksum and length (stuffed), stop.
fn framed(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 6);
    out.extend_from_slice(&[
        START,
        STUFFING,
        stuffed(crc8(payload)),
        STUFFING,
        stuffed(payload.len() as u8),
    ]);
    out.extend_from_slice(payload);
    out.push(STOP);
    out
}

/// The pulse shape of a channel: one biphasic pulse, a doublet or a triplet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum PulseMode {
    Single = 0,
    Doublet = 1,
    Triplet = 2,
}

/// InitChannelListMode's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelListMode {
    /// the channels stimulated, 1 to 8, ascending
    pub channels: Vec<u8>,
    /// the channels on which only every (low_frequency_factor + 1)-th pulse is sent
    pub low_frequency_channels: Vec<u8>,
    /// 0 to 7
    pub low_frequency_factor: u8,
    /// ms between the pulses of a doublet or triplet and between channels, 2 to 129
    pub inter_pulse_interval: u8,
    /// ms between two pulses of a channel (1 / frequency), 8 to 1025 in steps of 0.5
    pub main_stimulation_interval: f64,
}

fn channel_bits(channels: &[u8]) -> u8 {
    channels.iter().fold(0, |bits, c| bits | 1 << (c - 1))
}

impl ChannelListMode {
    pub fn check(&self) -> Result<(), String> {
        if self.channels.is_empty() {
            return Err("no channel to stimulate".into());
        }
        for (i, c) in self.channels.iter().enumerate() {
            if !(1..=8).contains(c) {
                return Err(format!("channel {c}: expected 1 to 8"));
            }
            if i > 0 && *c <= self.channels[i - 1] {
                return Err(format!(
                    "channel {c}: the channels must be ascending and distinct"
                ));
            }
        }
        if let Some(c) = self
            .low_frequency_channels
            .iter()
            .find(|c| !self.channels.contains(c))
        {
            return Err(format!(
                "low-frequency channel {c} is not a stimulated channel"
            ));
        }
        if self.low_frequency_factor > 7 {
            return Err(format!(
                "low frequency factor {}: expected 0 to 7",
                self.low_frequency_factor
            ));
        }
        if !(2..=129).contains(&self.inter_pulse_interval) {
            return Err(format!(
                "inter-pulse interval {} ms: expected 2 to 129 ms",
                self.inter_pulse_interval
            ));
        }
        let interval = self.main_stimulation_interval;
        if !(MIN_MAIN_INTERVAL_MS..=MAX_MAIN_INTERVAL_MS).contains(&interval)
            || (interval * 2.0).fract() != 0.0
        {
            return Err(format!(
                "main stimulation interval {interval} ms: expected 8 to 1025 ms in steps of 0.5 ms"
            ));
        }
        Ok(())
    }
}

/// InitChannelListMode: the channels, the intervals; the device answers with
/// InitChannelListModeAck.
pub fn init_channel_list_mode(number: u8, mode: &ChannelListMode) -> Result<Vec<u8>, String> {
    mode.check()?;
    // main interval = coded * 0.5 ms + 1 ms, coded in 11 bits: 3 in the first byte
    let coded = ((mode.main_stimulation_interval - 1.0) * 2.0) as u16;
    let data = [
        mode.low_frequency_factor,
        channel_bits(&mode.channels),
        channel_bits(&mode.low_frequency_channels),
        // inter-pulse interval = coded * 0.5 ms + 1.5 ms
        ((mode.inter_pulse_interval as f64 - 1.5) * 2.0) as u8,
        (coded >> 8) as u8,
        (coded & 0xFF) as u8,
        0, // mode 0: the channel list mode's only one here
    ];
    Ok(packet(number, Command::InitChannelListMode, &data))
}

/// One channel's pulse in StartChannelListMode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelPulse {
    pub mode: PulseMode,
    /// 0 to 500 us (the device delivers at least 20 us when the current is not 0)
    pub pulse_width: u16,
    /// 0 to 130 mA
    pub current: u8,
}

/// StartChannelListMode: a pulse for each initialised channel, in their order; sent
/// again to change them (the device answers StartChannelListModeAck each time).
pub fn start_channel_list_mode(number: u8, pulses: &[ChannelPulse]) -> Result<Vec<u8>, String> {
    let mut data = Vec::with_capacity(4 * pulses.len());
    for (i, p) in pulses.iter().enumerate() {
        if p.pulse_width > MAX_PULSE_WIDTH_US {
            return Err(format!(
                "channel {}: pulse width {} us above the device's {MAX_PULSE_WIDTH_US} us",
                i + 1,
                p.pulse_width
            ));
        }
        if p.current > MAX_CURRENT_MA {
            return Err(format!(
                "channel {}: current {} mA above the device's {MAX_CURRENT_MA} mA",
                i + 1,
                p.current
            ));
        }
        data.extend_from_slice(&[
            p.mode as u8,
            (p.pulse_width >> 8) as u8,
            (p.pulse_width & 0xFF) as u8,
            p.current,
        ]);
    }
    Ok(packet(number, Command::StartChannelListMode, &data))
}

pub fn stop_channel_list_mode(number: u8) -> Vec<u8> {
    packet(number, Command::StopChannelListMode, &[])
}

pub fn watchdog(number: u8) -> Vec<u8> {
    packet(number, Command::Watchdog, &[])
}

/// GetStimulationMode, with its header stuffed as the protocol says (81, then the byte
/// XOR 0x55) rather than in pysciencemode's form: its command byte, 0x0A, is reserved,
/// and pysciencemode's packet (the command as 0x5F in place) reads as command 95, which
/// no device knows. The packet number is stuffed alike, so the device reads (and
/// echoes) `number` itself.
pub fn get_stimulation_mode(number: u8) -> Vec<u8> {
    let mut payload = Vec::with_capacity(4);
    for b in [number, Command::GetStimulationMode as u8] {
        push_stuffed(&mut payload, b);
    }
    framed(&payload)
}

/// InitAck, answering the device's Init: its packet number, result 0.
pub fn init_ack(init_number: u8) -> Vec<u8> {
    packet(init_number, Command::InitAck, &[0])
}

/// A decoded packet: its number, command byte and data (unstuffed).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    pub number: u8,
    pub command: u8,
    pub data: Vec<u8>,
}

/// Why bytes are not a packet.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// more bytes are needed
    Incomplete,
    /// not a packet: the reason
    Invalid(String),
}

/// Decode the packet at the start of `bytes` (which begins with START): the frame and
/// the bytes it took. The checksum and the length are checked.
pub fn decode(bytes: &[u8]) -> Result<(Frame, usize), DecodeError> {
    let invalid = |why: String| Err(DecodeError::Invalid(why));
    if bytes.is_empty() {
        return Err(DecodeError::Incomplete);
    }
    if bytes[0] != START {
        return invalid(format!("starts with {:02X}, not F0", bytes[0]));
    }
    // the checksum and the length (bytes 2 and 4) are XORed whatever they are, so they
    // may read as the stop byte; the packet number, the command and the stuffed data
    // never do: the packet ends at the first stop byte from byte 5 on
    let Some(end) = bytes.iter().skip(5).position(|b| *b == STOP).map(|i| i + 5) else {
        return if bytes.len() > 2 * 69 {
            invalid("no stop byte within a packet's length".into())
        } else {
            Err(DecodeError::Incomplete)
        };
    };
    let raw = &bytes[..=end];
    if raw.len() < 8 || raw[1] != STUFFING || raw[3] != STUFFING {
        return invalid(format!("a malformed header ({})", hex(raw)));
    }
    let checksum = stuffed(raw[2]);
    let length = stuffed(raw[4]) as usize;
    let payload = &raw[5..raw.len() - 1];
    if payload.len() != length {
        return invalid(format!(
            "length {length} but {} payload bytes ({})",
            payload.len(),
            hex(raw)
        ));
    }
    if crc8(payload) != checksum {
        return invalid(format!(
            "checksum {checksum:02X} but the payload's is {:02X} ({})",
            crc8(payload),
            hex(raw)
        ));
    }
    let mut plain = Vec::with_capacity(payload.len());
    let mut i = 0;
    while i < payload.len() {
        if payload[i] == STUFFING {
            let Some(next) = payload.get(i + 1) else {
                return invalid(format!("a stuffing byte at the end ({})", hex(raw)));
            };
            plain.push(stuffed(*next));
            i += 2;
        } else {
            plain.push(payload[i]);
            i += 1;
        }
    }
    if plain.len() < 2 {
        return invalid(format!("no command ({})", hex(raw)));
    }
    // the number and the command as they are on the wire (pysciencemode reads them so):
    // a reserved number sent in pysciencemode's form reads as its XOR with 0x55, which
    // no decoder can tell from that value; no command byte is either
    Ok((
        Frame {
            number: plain[0],
            command: plain[1],
            data: plain[2..].to_vec(),
        },
        raw.len(),
    ))
}

pub fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// What the device answered, as pysciencemode reads it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Answer {
    /// the device's Init (after power-up or a reset): to be answered by InitAck
    Init {
        number: u8,
    },
    GetStimulationModeAck {
        result: i8,
        mode: u8,
    },
    InitChannelListModeAck {
        result: i8,
    },
    StartChannelListModeAck {
        result: i8,
    },
    StopChannelListModeAck {
        result: i8,
    },
    /// the device stopped stimulating: -1 emergency switch, -2 electrode, -3 module
    StimulationError {
        code: i8,
    },
    UnknownCommand,
    /// a command this host does not expect from a device
    Other {
        command: u8,
    },
}

impl Answer {
    pub fn from_frame(frame: &Frame) -> Answer {
        let byte = |i: usize| frame.data.get(i).copied().unwrap_or(0);
        let signed = |i: usize| byte(i) as i8;
        match Command::from_byte(frame.command) {
            Some(Command::Init) => Answer::Init {
                number: frame.number,
            },
            Some(Command::GetStimulationModeAck) => Answer::GetStimulationModeAck {
                result: signed(0),
                mode: byte(1),
            },
            Some(Command::InitChannelListModeAck) => {
                Answer::InitChannelListModeAck { result: signed(0) }
            }
            Some(Command::StartChannelListModeAck) => {
                Answer::StartChannelListModeAck { result: signed(0) }
            }
            Some(Command::StopChannelListModeAck) => {
                Answer::StopChannelListModeAck { result: signed(0) }
            }
            Some(Command::StimulationError) => Answer::StimulationError { code: signed(0) },
            Some(Command::UnknownCommand) => Answer::UnknownCommand,
            _ => Answer::Other {
                command: frame.command,
            },
        }
    }

    /// pysciencemode's words for the answer (its `acks` module), where it has some.
    pub fn words(&self) -> Option<&'static str> {
        let result = |r: i8, ok: &'static str| match r {
            0 => Some(ok),
            r => stimulation_error_words(r),
        };
        match *self {
            Answer::Init { .. } => Some("InitAck"),
            Answer::GetStimulationModeAck { result: 0, mode } => match mode {
                0 => Some("Start Mode"),
                1 => Some("Stimulation initialized"),
                2 => Some("Stimulation started"),
                _ => None,
            },
            Answer::GetStimulationModeAck { result: r, .. } => stimulation_error_words(r),
            Answer::InitChannelListModeAck { result: r } => result(r, "Stimulation initialized"),
            Answer::StartChannelListModeAck { result: r } => result(r, "Stimulation started"),
            Answer::StopChannelListModeAck { result: r } => result(r, "Stimulation stopped"),
            Answer::StimulationError { code } => match code {
                -1 => Some("Emergency switch activated/not connected"),
                -2 => Some("Electrode error"),
                -3 => Some("Stimulation module error"),
                _ => None,
            },
            Answer::UnknownCommand | Answer::Other { .. } => None,
        }
    }
}

/// The result codes of the acknowledgements, in pysciencemode's words.
pub fn stimulation_error_words(result: i8) -> Option<&'static str> {
    match result {
        -1 => Some("Transfer error"),
        -2 => Some("Parameter error"),
        -3 => Some("Wrong mode error"),
        -8 => Some(" Busy error"),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc8_is_crc_8_smbus() {
        // the catalogue's check value of CRC-8/SMBUS
        assert_eq!(crc8(b"123456789"), 0xF4);
    }

    #[test]
    fn a_packet_decodes_to_what_was_encoded() {
        for number in 0..=255u8 {
            let pulses = [ChannelPulse {
                mode: PulseMode::Doublet,
                pulse_width: 0x10A, // a reserved low byte (0A)
                current: 0x55,      // and a reserved current
            }];
            let p = start_channel_list_mode(number, &pulses).unwrap();
            let (frame, used) = decode(&p).unwrap();
            assert_eq!(used, p.len());
            if !RESERVED.contains(&number) {
                assert_eq!(frame.number, number);
            }
            assert_eq!(frame.command, Command::StartChannelListMode as u8);
            assert_eq!(frame.data, [1, 1, 0x0A, 0x55]);
        }
        // a packet cut short is incomplete; a changed byte breaks the checksum
        let p = stop_channel_list_mode(7);
        assert_eq!(decode(&p[..p.len() - 1]), Err(DecodeError::Incomplete));
        let mut broken = p.clone();
        broken[5] ^= 1;
        assert!(matches!(decode(&broken), Err(DecodeError::Invalid(_))));
    }

    #[test]
    fn out_of_range_settings_are_refused_naming_them() {
        let pulse = |pulse_width, current| ChannelPulse {
            mode: PulseMode::Single,
            pulse_width,
            current,
        };
        let e = start_channel_list_mode(0, &[pulse(501, 10)]).unwrap_err();
        assert!(
            e.contains("pulse width 501 us above the device's 500 us"),
            "{e}"
        );
        let e = start_channel_list_mode(0, &[pulse(100, 131)]).unwrap_err();
        assert!(
            e.contains("current 131 mA above the device's 130 mA"),
            "{e}"
        );
        let mode = ChannelListMode {
            channels: vec![1],
            low_frequency_channels: vec![],
            low_frequency_factor: 0,
            inter_pulse_interval: 2,
            main_stimulation_interval: 7.0,
        };
        let e = init_channel_list_mode(0, &mode).unwrap_err();
        assert!(e.contains("main stimulation interval 7 ms"), "{e}");
    }
}
