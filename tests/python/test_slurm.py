"""The sweep on a real Slurm scheduler: a single-node cluster on this machine
(scripts/slurm-local-cluster), a 2,000-configuration sweep submitted as a 4-task job
array (scripts/slurm-sweep) and merged, byte for byte the single-process result; one
task cancelled mid-run and resubmitted, still identical."""

import os
import pathlib
import re
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SWEEP = ROOT / "orchestrator" / "sweeps" / "cluster_patients.toml"
SHARDS = 4


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    state = tmp_path_factory.mktemp("slurm")
    up = subprocess.run([str(ROOT / "scripts" / "slurm-local-cluster"), "up", str(state)], capture_output=True, text=True)
    assert up.returncode == 0, up.stdout + up.stderr
    os.environ["SLURM_CONF"] = str(state / "slurm.conf")
    yield state
    subprocess.run([str(ROOT / "scripts" / "slurm-local-cluster"), "down", str(state)], capture_output=True, text=True)
    os.environ.pop("SLURM_CONF", None)


@pytest.fixture(scope="module")
def single_process(fes_ilc, tmp_path_factory):
    out = tmp_path_factory.mktemp("single")
    started = time.monotonic()
    subprocess.run([fes_ilc, "-q", "sweep", str(SWEEP), "--out", str(out)], check=True)
    return out / "sweep.csv", time.monotonic() - started


def submit(out, *extra):
    done = subprocess.run([str(ROOT / "scripts" / "slurm-sweep"), str(SWEEP), str(out), str(SHARDS), "--max-parallel", "2", *extra],
                          capture_output=True, text=True, check=True)
    ids = dict(line.split() for line in done.stdout.splitlines() if line.split()[0] in ("array", "merge"))
    return ids["array"], ids["merge"]


def queued(job):
    """Whether any part of the job (an array's tasks included) is still in the queue."""
    out = subprocess.run(["squeue", "-h", "-j", job, "-o", "%i %T"], capture_output=True, text=True).stdout
    return out.strip() != ""


def wait(job, timeout=240):
    started = time.monotonic()
    while queued(job):
        assert time.monotonic() - started < timeout, f"job {job} still queued after {timeout} s"
        time.sleep(0.2)


def finished_jobs(cluster):
    """The scheduler's record of finished jobs (jobcomp/filetxt): JobId -> fields."""
    path = cluster / "log" / "jobs.txt"
    records = {}
    if path.exists():
        for line in path.read_text().splitlines():
            fields = dict(re.findall(r"(\w+)=(\S*)", line))
            records[fields["JobId"]] = fields
    return records


def rows(csv):
    lines = csv.read_text().splitlines()
    return [int(line.split(",")[0]) for line in lines[1:]]


def test_job_array_gives_the_single_process_file(cluster, single_process, tmp_path):
    reference, single_seconds = single_process
    started = time.monotonic()
    array, merge = submit(tmp_path / "run")
    wait(array)
    wait(merge)
    cluster_seconds = time.monotonic() - started
    merged = tmp_path / "run" / "merged" / "sweep.csv"
    assert merged.exists(), (tmp_path / "run").joinpath(f"merge-{merge}.log").read_text()
    assert merged.read_bytes() == reference.read_bytes()
    assert rows(merged) == list(range(2000))
    # four separate Slurm jobs ran the four tasks, each with its log beside its shard
    records = [r for r in finished_jobs(cluster).values() if r.get("ArrayJobId") == array]
    assert sorted(int(r["ArrayTaskId"]) for r in records) == list(range(SHARDS))
    assert len({r["JobId"] for r in records}) == SHARDS
    assert all(r["JobState"] == "COMPLETED" for r in records)
    for i in range(SHARDS):
        log = tmp_path / "run" / f"shard-{i}" / f"slurm-{array}_{i}.log"
        assert f"array {array} task {i} of {SHARDS}" in log.read_text()
    print(f"single process (2 threads): {single_seconds:.1f} s; {SHARDS}-task array, 2 at a time, merged: {cluster_seconds:.1f} s")


def test_a_cancelled_task_resubmitted_still_gives_the_same_file(cluster, single_process, tmp_path):
    reference, _ = single_process
    out = tmp_path / "run"
    array, merge = submit(out)
    partial = out / "shard-1" / "sweep.partial.csv"
    # cancel task 1 once it has written some of its rows, while it runs
    started = time.monotonic()
    while not (partial.exists() and len(partial.read_text().splitlines()) > 40):
        assert time.monotonic() - started < 120, "task 1 never started writing"
        time.sleep(0.02)
    subprocess.run(["scancel", f"{array}_1"], check=True)
    # task 2 is killed and requeued by the scheduler once it has written some rows: it
    # must resume in its own shard folder (its log, appended to, shows both starts)
    requeued = out / "shard-2" / "sweep.partial.csv"
    started = time.monotonic()
    while not (requeued.exists() and len(requeued.read_text().splitlines()) > 40):
        assert time.monotonic() - started < 120, "task 2 never started writing"
        time.sleep(0.02)
    subprocess.run(["scontrol", "requeue", f"{array}_2"], check=True)
    # Slurm holds a requeued job back for a while (its begin time moves about two minutes
    # ahead); let it start again at once, as an operator would
    started = time.monotonic()
    while time.monotonic() - started < 30:
        state = subprocess.run(["squeue", "-h", "-j", f"{array}_2", "-o", "%T"], capture_output=True, text=True).stdout.strip()
        if state == "PENDING":
            subprocess.run(["scontrol", "update", f"JobId={array}_2", "StartTime=now"], capture_output=True)
            break
        time.sleep(0.1)
    wait(array)
    log2 = (out / "shard-2" / f"slurm-{array}_2.log").read_text()
    assert "restart 0" in log2 and "restart 1" in log2, log2
    assert rows(out / "shard-2" / "sweep.csv") == list(range(2, 2000, SHARDS))
    # the merge job depended on every task: with task 1 cancelled it is removed
    wait(merge)
    assert not (out / "merged" / "sweep.csv").exists()
    kept = len(partial.read_text().splitlines()) - 1
    assert 0 < kept < 500, f"task 1 kept {kept} of its 500 rows"
    records = finished_jobs(cluster)
    task1 = [r for r in records.values() if r.get("ArrayJobId") == array and r.get("ArrayTaskId") == "1"]
    assert task1 and task1[0]["JobState"] == "CANCELLED", task1
    # resubmit task 1 alone: it resumes in its shard folder, and a new merge follows
    again, merge = submit(out, "--tasks", "1")
    wait(again)
    wait(merge)
    merged = out / "merged" / "sweep.csv"
    assert merged.exists(), (out / f"merge-{merge}.log").read_text()
    assert merged.read_bytes() == reference.read_bytes()
    indices = rows(merged)
    assert indices == list(range(2000)), "no configuration missing or duplicated"
    log = (out / "shard-1" / f"slurm-{again}_1.log").read_text()
    # the resubmitted task ran only what the cancelled one had not written
    assert f"500 configurations: {500 - kept} run (0 failed), {kept} already done" in log, log
    shard1 = rows(out / "shard-1" / "sweep.csv")
    assert shard1 == list(range(1, 2000, SHARDS))
