"""Every binary we ship, run: the Windows build of fes-ilc with the FMUs' win64 DLLs
under Wine, the ARM64 build with their aarch64-linux libraries under qemu-user, each
against the x86-64 Linux run of the same command.

The paper's numbers must agree within TOLERANCE: the three builds compile the same
source, but each platform's C library computes exp, sin and pow in its own way (glibc's
libm on Linux, mingw-w64's on Windows), so the whole-muscle scenarios may differ in the
last bits of a double. The linear scenarios have been bit-identical on every platform.
"""

import json
import math
import re
import pathlib
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
WINDOWS_EXE = ROOT / "target" / "x86_64-pc-windows-gnu" / "release" / "fes-ilc.exe"
ARM64_EXE = ROOT / "target" / "aarch64-unknown-linux-gnu" / "release" / "fes-ilc"
WINE_RUN = ROOT / "tests" / "platforms" / "wine-run"
AARCH64_SYSROOT = "/usr/aarch64-linux-gnu"

# absolute, in the unit of each number (m for RMSE, m/s for velocities, the controller's
# units for the rest); what we have measured is below 1e-15
TOLERANCE = 1e-12


def _need(path, how):
    assert path.exists(), f"{path} missing: {how}"


# what Wine itself may print on stderr (its client's and loader's diagnostics, e.g.
# "wine client error:e8: write: Bad file descriptor" when a client races the server's
# shutdown under load): not fes-ilc's output, so not compared
WINE_DIAGNOSTIC = re.compile(r"wine client error:[^\n]*\n?|^wine: [^\n]*\n?|^[0-9a-f]{4}:(err|fixme|warn):[^\n]*\n?",
                             re.MULTILINE)


@pytest.fixture(scope="session")
def wine():
    """Run the Windows fes-ilc.exe under Wine, in the tests' own prefix, with the
    stand-in bcryptprimitives.dll that Wine 8.0 lacks (see tests/platforms/wine-run).
    Wine's own diagnostics are taken out of stderr before it is compared.

    (A wineserver kept running for the whole session would spare the restarts, but the
    services it starts keep the pipes of the client that started them open, and a
    captured run then never ends.)"""
    _need(WINDOWS_EXE, "scripts/build-fes-ilc")
    assert shutil.which("wine"), "wine missing: scripts/install-system-deps --test"

    def run(args, cwd=ROOT, timeout=900):
        result = subprocess.run([str(WINE_RUN), str(WINDOWS_EXE), *args], cwd=cwd,
                                capture_output=True, text=True, timeout=timeout)
        result.stderr = WINE_DIAGNOSTIC.sub("", result.stderr)
        return result

    def windows_path(path):
        return subprocess.run([str(WINE_RUN), "winepath.exe", "-w", str(path)], check=True,
                              capture_output=True, text=True, timeout=300).stdout.strip()

    run.windows_path = windows_path
    return run


@pytest.fixture(scope="session")
def qemu():
    """Run the ARM64 fes-ilc under qemu-user, with Debian's aarch64 C library."""
    _need(ARM64_EXE, "scripts/build-fes-ilc")
    assert shutil.which("qemu-aarch64"), "qemu-aarch64 missing: scripts/install-system-deps --test"

    def run(args, cwd=ROOT, timeout=1800):
        return subprocess.run(["qemu-aarch64", "-L", AARCH64_SYSROOT, str(ARM64_EXE), *args],
                              cwd=cwd, capture_output=True, text=True, timeout=timeout)

    return run


@pytest.fixture(scope="session")
def linux(fes_ilc):
    def run(args, cwd=ROOT, timeout=900):
        return subprocess.run([fes_ilc, *args], cwd=cwd, capture_output=True, text=True,
                              timeout=timeout)

    return run


def _compare_numbers(ours, theirs, where, worst):
    """Walk two JSON values; numbers within TOLERANCE, everything else equal."""
    if isinstance(ours, dict):
        assert isinstance(theirs, dict) and ours.keys() == theirs.keys(), where
        for key in ours:
            _compare_numbers(ours[key], theirs[key], f"{where}.{key}", worst)
    elif isinstance(ours, list):
        assert isinstance(theirs, list) and len(ours) == len(theirs), where
        for i, (a, b) in enumerate(zip(ours, theirs)):
            _compare_numbers(a, b, f"{where}[{i}]", worst)
    elif isinstance(ours, (int, float)) and not isinstance(ours, bool):
        assert isinstance(theirs, (int, float)) and not isinstance(theirs, bool), where
        assert math.isfinite(ours) and math.isfinite(theirs), where
        difference = abs(ours - theirs)
        assert difference <= TOLERANCE, f"{where}: {ours!r} against {theirs!r}"
        worst[0] = max(worst[0], difference)
        worst[1] += 1
    else:
        assert ours == theirs, f"{where}: {ours!r} against {theirs!r}"


def _compare_paper_folders(reference, other, platform):
    """summary.json number by number, every scenario CSV column by column, the report
    and the list of files; returns the largest difference seen."""
    assert sorted(p.name for p in reference.iterdir()) == sorted(p.name for p in other.iterdir())
    worst = [0.0, 0]
    _compare_numbers(json.loads((reference / "summary.json").read_text()),
                     json.loads((other / "summary.json").read_text()), "summary", worst)
    numbers = worst[1]
    # every per-trial number of every scenario took part
    summary = json.loads((reference / "summary.json").read_text())
    per_trial = sum(len(s["trials"]) for s in summary["scenarios"])
    assert per_trial >= 16 * 8 and numbers >= 6 * per_trial, (per_trial, numbers)
    bit_identical = []
    for csv in sorted(reference.glob("*.csv")):
        ours = np.genfromtxt(csv, delimiter=",", names=True)
        theirs = np.genfromtxt(other / csv.name, delimiter=",", names=True)
        assert ours.dtype.names == theirs.dtype.names, csv.name
        assert ours.shape == theirs.shape and ours.size > 200, csv.name
        for column in ours.dtype.names:
            difference = np.max(np.abs(ours[column] - theirs[column]))
            assert difference <= TOLERANCE, f"{platform} {csv.name} {column}: {difference}"
            worst[0] = max(worst[0], float(difference))
        if csv.read_bytes() == (other / csv.name).read_bytes():
            bit_identical.append(csv.name)
    # the linear model needs no libm function whose last bit differs by platform
    assert "scenario1_pd.csv" in bit_identical and "scenario2_pilc_L0.1.csv" in bit_identical
    # the report rounds to 0.0001 m: it reads the same
    assert (reference / "report.md").read_text() == (other / "report.md").read_text()
    print(f"{platform}: {numbers} numbers of summary.json and {len(list(reference.glob('*.csv')))} "
          f"CSVs within {worst[0]:.3g} of linux64; bit-identical CSVs: {len(bit_identical)}")
    return worst[0]


def test_windows_build_runs_the_paper_with_the_win64_dlls(wine, fes_ilc_paper, tmp_path):
    reference = fes_ilc_paper(0, False)
    out = tmp_path / "paper windows"
    # a drive letter and backslashes, as a Windows user types it
    target = wine.windows_path(out)
    assert target.startswith("Z:\\"), target
    result = wine(["-q", "paper", "--feedthrough", "direct", "--out", target])
    assert result.returncode == 0, result.stderr
    _compare_paper_folders(reference, out, "win64")


def test_arm64_build_runs_the_paper_with_the_aarch64_libraries(qemu, fes_ilc_paper, tmp_path):
    reference = fes_ilc_paper(0, False)
    out = tmp_path / "paper-arm64"
    result = qemu(["-q", "paper", "--feedthrough", "direct", "--out", str(out)])
    assert result.returncode == 0, result.stderr
    _compare_paper_folders(reference, out, "aarch64-linux")


@pytest.mark.parametrize("model", ["FesPlant", "FesController"])
def test_each_build_loads_the_binary_of_its_own_platform(model, linux, wine, qemu):
    fmu = str(ROOT / "target" / "fmu" / f"{model}.fmu")
    for run, binary in [(linux, f"binaries/linux64/{model}.so"),
                        (wine, f"binaries/win64/{model}.dll"),
                        (qemu, f"binaries/aarch64-linux/{model}.so")]:
        result = run(["info", fmu])
        assert result.returncode == 0, result.stderr
        lines = result.stdout.splitlines()
        assert "Platforms       aarch64-linux, linux64, win64" in lines, result.stdout
        library = [line for line in lines if line.startswith("Library ")]
        assert library and library[0].split()[1] == binary, library


def test_each_build_runs_the_fmi3_controller_with_its_own_platforms_binary(linux, wine, qemu, tmp_path):
    """The FMI 3.0 archive under FMI 3.0's platform tuples: each build picks its own
    binary, and an array element set and recorded gives the linux64 series exactly."""
    fmu = str(ROOT / "target" / "fmu" / "fmi3" / "FesController.fmu")
    args = ["-q", "simulate", fmu, "--stop", "20.1", "--step", "0.05", "--set", "mode=1",
            "--set", "initialLearnedOffset[3]=0.01", "--output", "stimulation,learnedOffset,trialLearnedOffset[3]"]
    outputs = {}
    for name, run, binary in [("linux", linux, "binaries/x86_64-linux/FesController.so"),
                              ("wine", wine, "binaries/x86_64-windows/FesController.dll"),
                              ("qemu", qemu, "binaries/aarch64-linux/FesController.so")]:
        info = run(["info", fmu])
        assert info.returncode == 0, info.stderr
        lines = info.stdout.splitlines()
        assert "Platforms       aarch64-linux, x86_64-linux, x86_64-windows" in lines, info.stdout
        library = [line for line in lines if line.startswith("Library ")]
        assert library and library[0].split()[1] == binary, library
        out = tmp_path / f"{name}.csv"
        result = run([*args, "--out", str(out) if name != "wine" else wine.windows_path(out)])
        assert result.returncode == 0, result.stderr
        outputs[name] = out.read_text()
    assert outputs["linux"].count("\n") == 1 + 403  # the header and t = 0 .. 20.1 s
    assert outputs["wine"] == outputs["linux"]
    assert outputs["qemu"] == outputs["linux"]


def _archive(path, entries):
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries:
            z.writestr(name, data)


def _model_description(model):
    with zipfile.ZipFile(ROOT / "target" / "fmu" / f"{model}.fmu") as z:
        return z.read("modelDescription.xml")


def _without_platforms(model, folder, keep):
    """A copy of our FMU with the binaries of the platforms in `keep` only."""
    path = folder / f"{model}.fmu"
    with zipfile.ZipFile(ROOT / "target" / "fmu" / f"{model}.fmu") as source, \
            zipfile.ZipFile(path, "w") as copy:
        for item in source.infolist():
            parts = item.filename.split("/")
            if parts[0] == "binaries" and len(parts) > 2 and parts[1] not in keep:
                continue
            copy.writestr(item, source.read(item))
    return path.name


def test_an_fmu_without_this_platforms_binary_is_refused_naming_the_ones_it_has(
        linux, wine, qemu, tmp_path):
    cases = [
        (linux, "linux64", "FesPlant.so", ["win64"]),
        (wine, "win64", "FesPlant.dll", ["aarch64-linux", "linux64"]),
        (qemu, "aarch64-linux", "FesPlant.so", ["linux64", "win64"]),
    ]
    for run, platform, library, keep in cases:
        folder = tmp_path / platform
        folder.mkdir()
        name = _without_platforms("FesPlant", folder, keep)
        result = run(["info", name], cwd=folder)
        assert result.returncode == 2, (platform, result.stderr)
        assert result.stderr.strip() == (
            f"error: {name}: refused: no binary for this platform ({platform}): expected "
            f"binaries/{platform}/{library}; the FMU has binaries for {', '.join(keep)}"
        ), result.stderr


BAD_ENTRIES = {
    "parent": "../evil.txt",
    "parent_backslash": "resources\\..\\..\\evil.txt",
    "absolute": "/tmp/evil.txt",
    "drive": "C:\\evil.txt",
    "drive_relative": "C:evil.txt",
    "device": "resources/NUL",
    "device_with_extension": "resources/com1.txt",
    "stream": "resources/a.txt:hidden",
    "trailing_dot": "resources/a.",
    "reserved_character": "resources/a?b",
}


def _bad_archives(folder):
    description = _model_description("FesPlant")
    names = []
    for case, entry in BAD_ENTRIES.items():
        _archive(folder / f"{case}.fmu", [("modelDescription.xml", description), (entry, b"x")])
        names.append(f"{case}.fmu")
    # two names that are one file on Windows
    _archive(folder / "case_folded.fmu", [("modelDescription.xml", description),
                                          ("resources/Data.txt", b"1"),
                                          ("resources/data.TXT", b"2")])
    names.append("case_folded.fmu")
    return names


def test_every_platform_refuses_the_same_bad_archives_with_the_same_words(
        linux, wine, qemu, tmp_path):
    names = _bad_archives(tmp_path)
    for name in names:
        outcomes = {platform: run(["info", name], cwd=tmp_path)
                    for platform, run in [("linux64", linux), ("win64", wine),
                                          ("aarch64-linux", qemu)]}
        reference = outcomes["linux64"]
        assert reference.returncode == 2, (name, reference.stderr)
        assert f"error: {name}: refused: entry" in reference.stderr or \
            f"error: {name}: refused: the archive has two entries" in reference.stderr, \
            (name, reference.stderr)
        for platform, outcome in outcomes.items():
            assert (outcome.returncode, outcome.stderr) == (reference.returncode, reference.stderr), \
                (name, platform, outcome.stderr)
    # nothing was written outside the folder, on any platform
    assert not (tmp_path.parent / "evil.txt").exists()


FAILING_COMMANDS = [
    # a parameter the FMU's setter refuses (above its declared maximum)
    ["simulate", "FesController.fmu", "--stop", "1", "--set", "L=7", "--out", "x.csv"],
    # a parameter the FMU does not have
    ["simulate", "FesPlant.fmu", "--stop", "1", "--set", "notAParameter=1", "--out", "x.csv"],
    # a step that does not divide the trial
    ["paper", "--step", "0.03", "--out", "paper"],
    # no such FMU
    ["info", "missing.fmu"],
]


@pytest.mark.parametrize("command", FAILING_COMMANDS, ids=lambda c: " ".join(c[:4]))
def test_a_failing_command_fails_alike_on_every_platform(command, linux, wine, qemu, tmp_path):
    for model in ["FesPlant", "FesController"]:
        shutil.copy(ROOT / "target" / "fmu" / f"{model}.fmu", tmp_path)
    # the paper command finds its system from the working folder
    shutil.copytree(ROOT / "orchestrator" / "systems", tmp_path / "orchestrator" / "systems")
    (tmp_path / "target").symlink_to(ROOT / "target")
    outcomes = {platform: run(command, cwd=tmp_path)
                for platform, run in [("linux64", linux), ("win64", wine),
                                      ("aarch64-linux", qemu)]}
    reference = outcomes["linux64"]
    assert reference.returncode == 2, reference.stderr
    assert reference.stderr.startswith("error: "), reference.stderr
    for platform, outcome in outcomes.items():
        assert (outcome.returncode, outcome.stderr) == (reference.returncode, reference.stderr), \
            (platform, outcome.stderr)
    assert not (tmp_path / "x.csv").exists()


def test_a_virtual_patients_noise_and_torques_are_the_same_series_on_every_platform(linux, wine, qemu, tmp_path):
    """FesPlant's seeded noise, voluntary effort and random torque (ChaCha8 and the
    pure-Rust libm): the win64 and aarch64-linux binaries give linux64's series bit for
    bit, and the series is the noisy one."""
    fmu = str(ROOT / "target" / "fmu" / "FesPlant.fmu")
    stimulation = tmp_path / "stimulation.csv"
    stimulation.write_text("time,stimulation\n0,0\n1,0\n1,0.5\n10,0.5\n")
    outputs = {}
    for name, run in [("linux", linux), ("wine", wine), ("qemu", qemu)]:
        out = tmp_path / f"{name}.csv"
        path = (lambda p: wine.windows_path(p)) if name == "wine" else str
        result = run(["-q", "simulate", fmu, "--stop", "10", "--step", "0.05",
                      "--set", "positionNoise=0.0005", "--set", "velocityNoise=0.005", "--set", "noiseSeed=7",
                      "--set", "effortTorque=0.03", "--set", "disturbanceTorque=0.005",
                      "--input", path(stimulation),
                      "--output", "position,velocity,truePosition,trueVelocity,patientTorque",
                      "--out", path(out)])
        assert result.returncode == 0, f"{name}: {result.stderr}"
        outputs[name] = out.read_text()
    assert outputs["linux"].count("\n") == 1 + 201
    assert outputs["wine"] == outputs["linux"]
    assert outputs["qemu"] == outputs["linux"]
    from csv import DictReader
    rows = list(DictReader(outputs["linux"].splitlines()))
    assert any(abs(float(r["position"]) - float(r["truePosition"])) > 1e-5 for r in rows)
    assert any(float(r["patientTorque"]) != 0.0 for r in rows)
