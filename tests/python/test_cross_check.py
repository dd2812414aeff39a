"""The FMI Cross-Check layout of our FMUs (scripts/cross-check): fmpy's simulate_fmu with
<Model>_in.csv reproduces <Model>_ref.csv, and fmpy's vendor-repository validation finds no
problem in the exported FMUs nor in fmpy's import results filed beside them."""

import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import read_csv, validate_repo
from fmpy.util import read_ref_opt_file

ROOT = pathlib.Path(__file__).resolve().parents[2]
# fmpy 0.3.32 imports scipy.ndimage.filters, which SciPy 1.17 deprecates
pytestmark = pytest.mark.filterwarnings("ignore:Please import:DeprecationWarning")
TOLERANCE = 1e-9  # fmpy and fes-ilc run the same FMU with the same input semantics


@pytest.fixture(scope="module")
def vendor_repo(tmp_path_factory):
    out = tmp_path_factory.mktemp("cross-check")
    subprocess.run([str(ROOT / "scripts" / "cross-check"), str(out)], check=True, capture_output=True)
    return out


def model_folders(vendor_repo, platform="linux64"):
    return sorted((vendor_repo / "fmus" / "2.0" / "cs" / platform / "fes-ilc").glob("*/*"))


def fmpy_result(folder):
    model = folder.name
    options = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
    reference = read_csv(str(folder / f"{model}_ref.csv"))
    inputs = read_csv(str(folder / f"{model}_in.csv"))
    result = simulate_fmu(str(folder / f"{model}.fmu"), start_time=options["StartTime"], stop_time=options["StopTime"],
                          step_size=options["StepSize"], output_interval=options["StepSize"], input=inputs,
                          output=list(reference.dtype.names[1:]))
    return options, reference, result


def test_vendor_repo_validates(vendor_repo):
    folders = model_folders(vendor_repo)
    assert [f.name for f in folders] == ["FesController", "FesPlant"]
    for folder in folders:
        for suffix in (".fmu", "_ref.csv", "_ref.opt", "_in.csv"):
            assert (folder / f"{folder.name}{suffix}").is_file(), f"{folder.name}{suffix} missing"
        assert (folder / "ReadMe.md").is_file()
        for csv_file in folder.glob("*.csv"):
            assert csv_file.stat().st_size < 1e6, f"{csv_file} is over 1 MB"
            assert csv_file.read_text().splitlines()[0].startswith('"time"'), "header names must be quoted"
    # fmpy as the importing tool, its results filed as the rules say (9.2.4), so that the
    # validation also compares them with our references
    import fmpy
    for folder in folders:
        _, reference, result = fmpy_result(folder)
        results = vendor_repo / "results" / "2.0" / "cs" / "linux64" / "FMPy" / fmpy.__version__ / "fes-ilc" / folder.parent.name / folder.name
        results.mkdir(parents=True)
        with open(results / f"{folder.name}_out.csv", "w") as f:
            f.write(",".join(f'"{n}"' for n in reference.dtype.names) + "\n")
            for row in result:
                f.write(",".join(repr(float(row[n])) for n in reference.dtype.names) + "\n")
        (results / "passed").write_text("")
    fmu_count, result_count, problems = validate_repo(str(vendor_repo))
    assert problems == []
    # the two FMUs of the linux64 tree and of the win64 tree; fmpy's results for linux64
    assert (fmu_count, result_count) == (4, 2)


@pytest.mark.parametrize("model", ["FesPlant", "FesController"])
def test_the_win64_tree_holds_the_same_fmu_and_the_windows_binarys_results(vendor_repo, model):
    linux = next(f for f in model_folders(vendor_repo) if f.name == model)
    windows = next(f for f in model_folders(vendor_repo, "win64") if f.name == model)
    assert (linux / f"{model}.fmu").read_bytes() == (windows / f"{model}.fmu").read_bytes()
    assert (linux / f"{model}_ref.opt").read_text() == (windows / f"{model}_ref.opt").read_text()
    assert "win64 binary" in (windows / "ReadMe.md").read_text()
    ours, theirs = read_csv(str(linux / f"{model}_ref.csv")), read_csv(str(windows / f"{model}_ref.csv"))
    assert ours.dtype.names == theirs.dtype.names and len(ours) == len(theirs) > 200
    for name in ours.dtype.names:
        # the Windows build of fes-ilc with the FMU's win64 DLL, under Wine: the
        # linear plant and the controller need no libm function whose last bits differ
        difference = np.max(np.abs(ours[name].astype(float) - theirs[name].astype(float)))
        assert difference <= 1e-12, f"{model}.{name}: win64 differs from linux64 by {difference}"


@pytest.mark.parametrize("model", ["FesPlant", "FesController"])
def test_fmpy_reproduces_the_reference_results(vendor_repo, model):
    folder = next(f for f in model_folders(vendor_repo) if f.name == model)
    options, reference, result = fmpy_result(folder)
    outputs = list(reference.dtype.names[1:])
    assert len(result) == len(reference)
    assert np.max(np.abs(result["time"] - reference["time"])) < 1e-12
    for name in outputs:
        difference = np.max(np.abs(result[name].astype(float) - reference[name]))
        assert difference <= TOLERANCE, f"{model}.{name}: max difference {difference}"
    # and the cross-check's own comparison (tubes around the reference)
    assert validate_result(result, reference, options["StartTime"], options["StopTime"]) is None
