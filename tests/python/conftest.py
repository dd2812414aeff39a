import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(pathlib.Path(__file__).parent))


@pytest.fixture(scope="session")
def plant_fmu():
    path = ROOT / "target" / "fmu" / "FesPlant.fmu"
    assert path.exists(), f"{path} missing: run scripts/build-fmus"
    return str(path)


@pytest.fixture(scope="session")
def controller_fmu():
    path = ROOT / "target" / "fmu" / "FesController.fmu"
    assert path.exists(), f"{path} missing: run scripts/build-fmus"
    return str(path)


@pytest.fixture(scope="session")
def paper_tables():
    return json.loads((ROOT / "orchestrator" / "data" / "paper-tables.json").read_text())


@pytest.fixture(scope="session")
def fes_ilc():
    path = ROOT / "target" / "release" / "fes-ilc"
    assert path.exists(), f"{path} missing: run cargo build --release -p orchestrator"
    return str(path)


FEEDTHROUGH = {0: "direct", 1: "predicted"}


@pytest.fixture(scope="session")
def fes_ilc_paper(fes_ilc, tmp_path_factory):
    """fes-ilc paper for each (feedthrough, ordering), run once."""
    runs = {}

    def get(feedthrough, jacobi):
        key = (feedthrough, jacobi)
        if key not in runs:
            out = tmp_path_factory.mktemp(f"paper_{FEEDTHROUGH[feedthrough]}_{'jacobi' if jacobi else 'gs'}")
            args = [fes_ilc, "-q", "paper", "--feedthrough", FEEDTHROUGH[feedthrough], "--out", str(out)]
            if jacobi:
                args.append("--jacobi")
            subprocess.run(args, check=True, cwd=ROOT, capture_output=True, text=True)
            runs[key] = out
        return runs[key]

    return get
