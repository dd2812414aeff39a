"""The ScienceMode2 packets of the `sciencemode2` crate against pysciencemode's (PyPI,
the PC side used with real RehaStim 2 devices), byte for byte, over random settings of
every command the stimulator FMU sends; and the device's answers read as pysciencemode
reads them."""

import pathlib
import random
import subprocess

import pytest
from pysciencemode import Channel, Device, Modes
from pysciencemode import acks
from pysciencemode import rehastim2_interface
from pysciencemode.utils import calc_electrode_number, packet_construction

ROOT = pathlib.Path(__file__).resolve().parents[2]
CASES = 1500


@pytest.fixture(scope="module")
def packets():
    subprocess.run(["cargo", "build", "--release", "--locked", "-q", "-p", "sciencemode2",
                    "--bin", "sciencemode2-packets"], cwd=ROOT, check=True)
    binary = ROOT / "target" / "release" / "sciencemode2-packets"

    def run(lines):
        done = subprocess.run([str(binary)], input="\n".join(lines) + "\n", capture_output=True,
                              text=True, check=True)
        return done.stdout.splitlines()
    return run


def pysciencemode_device():
    """A Rehastim2 object without its serial port: pysciencemode's own packet builders."""
    device = rehastim2_interface.Rehastim2.__new__(rehastim2_interface.Rehastim2)
    device.inter_pulse_interval = 2
    device.low_frequency_factor = 0
    return device


def hex_of(packet):
    return " ".join(f"{b:02X}" for b in packet)


def test_start_channel_list_mode_is_pysciencemodes_byte_for_byte(packets):
    rng = random.Random(24)
    lines, expected = [], []
    for _ in range(CASES):
        number = rng.randrange(256)
        count = rng.randint(1, 8)
        chosen = sorted(rng.sample(range(1, 9), count))
        channels = []
        for c in chosen:
            mode = rng.choice([Modes.SINGLE, Modes.DOUBLET, Modes.TRIPLET])
            # the device's ranges, and often the reserved bytes (0A, 55, 0F, 81, F0)
            pulse_width = rng.choice([rng.randint(20, 500), 0x0A + 256, 0x55, 0x81, 0xF0, 0x10F, 20, 500])
            current = rng.choice([rng.randint(0, 130), 0x0A, 0x55, 0x0F, 0])
            channels.append(Channel(mode=mode, no_channel=c, amplitude=current, pulse_width=pulse_width,
                                    device_type=Device.Rehastim2))
        device = pysciencemode_device()
        device.packet_count = number
        device.set_stimulation_signal(channels)
        expected.append(hex_of(device._packet_start_stimulation()))
        lines.append("start " + str(number) + " " + " ".join(
            f"{ch.get_mode()} {ch.get_pulse_width()} {ch.get_amplitude()}" for ch in channels))
    ours = packets(lines)
    assert len(ours) == CASES
    for line, o, e in zip(lines, ours, expected):
        assert o == e, f"{line}: ours {o}, pysciencemode {e}"


def test_init_channel_list_mode_is_pysciencemodes_byte_for_byte(packets):
    rng = random.Random(25)
    lines, expected = [], []
    for _ in range(CASES):
        number = rng.randrange(256)
        chosen = sorted(rng.sample(range(1, 9), rng.randint(1, 8)))
        low = [c for c in chosen if rng.random() < 0.3]
        channels = [Channel(mode="single", no_channel=c, amplitude=10, pulse_width=100,
                            enable_low_frequency=c in low, device_type=Device.Rehastim2) for c in chosen]
        interval = rng.choice([rng.randint(8, 1025), 8, 1025, 11, 43, 86, 129])
        inter_pulse = rng.randint(2, 129)
        factor = rng.randint(0, 7)
        device = pysciencemode_device()
        device.packet_count = number
        device.stimulation_interval = interval
        device.inter_pulse_interval = inter_pulse
        device.low_frequency_factor = factor
        device.electrode_number = calc_electrode_number(channels)
        device.electrode_number_low_frequency = calc_electrode_number(channels, enable_low_frequency=True)
        expected.append(hex_of(device._packet_init_stimulation()))
        lines.append(f"init {number} {factor} {inter_pulse} {interval} {','.join(map(str, chosen))} "
                     f"{','.join(map(str, low)) or '-'}")
    ours = packets(lines)
    for line, o, e in zip(lines, ours, expected):
        assert o == e, f"{line}: ours {o}, pysciencemode {e}"


def test_the_commands_without_data_are_pysciencemodes_for_every_packet_number(packets):
    lines, expected = [], []
    for number in range(256):
        for ours, theirs in [("stop", "StopChannelListMode"), ("watchdog", "Watchdog")]:
            lines.append(f"{ours} {number}")
            expected.append(hex_of(packet_construction(number, theirs)))
        # InitAck answers the device's Init with its number and result 0, as pysciencemode's _init_ack
        lines.append(f"initack {number}")
        expected.append(hex_of(rehastim2_interface.Rehastim2._init_ack(number)))
    ours = packets(lines)
    for line, o, e in zip(lines, ours, expected):
        assert o == e, f"{line}: ours {o}, pysciencemode {e}"


def test_the_devices_answers_are_read_as_pysciencemode_reads_them(packets):
    """Every acknowledgement with every result byte, and every StimulationError code:
    built as the device would (pysciencemode's packet_construction), read by ours and by
    pysciencemode's acks functions, which read the raw bytes at fixed places."""
    answers = {
        "InitChannelListModeAck": acks.init_stimulation_ack,
        "StartChannelListModeAck": acks.start_stimulation_ack,
        "StopChannelListModeAck": acks.stop_stimulation_ack,
    }
    lines, expected = [], []
    for name, read in answers.items():
        for result in range(-8, 1):
            for number in (0, 1, 77, 200):
                packet = packet_construction(number, name, [result & 0xFF])
                lines.append("decode " + hex_of(packet))
                expected.append(str(read(packet)))
    for code in (-1, -2, -3):
        packet = packet_construction(5, "StimulationError", [code & 0xFF])
        lines.append("decode " + hex_of(packet))
        expected.append(acks.rehastim_error(code))
    for mode in (0, 1, 2):
        packet = packet_construction(9, "GetStimulationModeAck", [0, mode])
        lines.append("decode " + hex_of(packet))
        expected.append(acks.get_mode_ack(packet))
    ours = packets(lines)
    for line, o, e in zip(lines, ours, expected):
        words = o.split(" | ", 1)[1]
        assert words == e, f"{line}: ours {o!r}, pysciencemode {e!r}"


def test_get_stimulation_mode_is_stuffed_as_the_protocol_says_where_pysciencemodes_is_not(packets):
    """GetStimulationMode's command byte (0x0A) is reserved: pysciencemode puts it in place
    as 0x5F, which a decoder that follows the protocol (81, then XOR 0x55) reads as
    command 95; ours stuffs it (81 5F) and reads as 10, with the packet number itself."""
    from rehastim2_emulator import decode
    numbers = list(range(256))
    ours = packets([f"getmode {n}" for n in numbers])
    for n, o in zip(numbers, ours):
        number, command, data = decode(bytes.fromhex(o.replace(" ", "")))
        assert (number, command, data) == (n, 10, []), (n, o)
        theirs = bytes(packet_construction(n, "GetStimulationMode"))
        assert decode(theirs)[1] == 95
