//! The packets of this crate for commands read from stdin, one per line, in hex on
//! stdout: what the tests compare with pysciencemode's (tests/python/test_sciencemode2.py).
//!
//! ```text
//! start NUMBER MODE PULSE_WIDTH CURRENT [MODE PULSE_WIDTH CURRENT ...]
//! init NUMBER LOW_FREQUENCY_FACTOR INTER_PULSE_INTERVAL MAIN_INTERVAL CHANNELS LOW_FREQUENCY_CHANNELS
//!      (channel lists comma-separated, `-` for none)
//! stop NUMBER | watchdog NUMBER | getmode NUMBER | initack NUMBER
//! decode HEX...   (prints the command, its fields and pysciencemode's words)
//! ```

use sciencemode2::*;
use std::io::BufRead;

fn channels(text: &str) -> Vec<u8> {
    if text == "-" {
        return Vec::new();
    }
    text.split(',')
        .map(|c| c.parse().expect("a channel"))
        .collect()
}

fn main() {
    let stdin = std::io::stdin();
    for line in stdin.lock().lines() {
        let line = line.expect("a line");
        let words: Vec<&str> = line.split_whitespace().collect();
        let number = |i: usize| -> u8 { words[i].parse().expect("a number") };
        let out = match words.first().copied() {
            Some("start") => {
                let pulses: Vec<ChannelPulse> = words[2..]
                    .chunks(3)
                    .map(|c| ChannelPulse {
                        mode: match c[0] {
                            "0" => PulseMode::Single,
                            "1" => PulseMode::Doublet,
                            _ => PulseMode::Triplet,
                        },
                        pulse_width: c[1].parse().expect("a pulse width"),
                        current: c[2].parse().expect("a current"),
                    })
                    .collect();
                start_channel_list_mode(number(1), &pulses).map(|p| hex(&p))
            }
            Some("init") => init_channel_list_mode(
                number(1),
                &ChannelListMode {
                    low_frequency_factor: number(2),
                    inter_pulse_interval: number(3),
                    main_stimulation_interval: words[4].parse().expect("an interval"),
                    channels: channels(words[5]),
                    low_frequency_channels: channels(words[6]),
                },
            )
            .map(|p| hex(&p)),
            Some("stop") => Ok(hex(&stop_channel_list_mode(number(1)))),
            Some("watchdog") => Ok(hex(&watchdog(number(1)))),
            Some("getmode") => Ok(hex(&get_stimulation_mode(number(1)))),
            Some("initack") => Ok(hex(&init_ack(number(1)))),
            Some("decode") => {
                let bytes: Vec<u8> = words[1..]
                    .iter()
                    .map(|b| u8::from_str_radix(b, 16).expect("a hex byte"))
                    .collect();
                match decode(&bytes) {
                    Ok((frame, _)) => {
                        let answer = Answer::from_frame(&frame);
                        Ok(format!(
                            "{:?} | {}",
                            answer,
                            answer.words().unwrap_or("None")
                        ))
                    }
                    Err(e) => Err(format!("{e:?}")),
                }
            }
            _ => Err(format!("unknown line: {line}")),
        };
        match out {
            Ok(text) => println!("{text}"),
            Err(e) => println!("error: {e}"),
        }
    }
}
