"""A sweep on an existing Dask cluster: a scheduler and a worker started as separate processes."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import distributed
import yaml

from harness.cases.loader import parse_case
from harness.cli.main import main
from harness.paths import data_path
from harness.sim.runner import run_case


def _start(args, log):
    return subprocess.Popen([sys.executable, "-m", *args], stdout=log, stderr=subprocess.STDOUT)


def test_sweep_runs_on_a_separate_scheduler_and_worker(tmp_path, monkeypatch):
    scheduler_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    scheduler = _start(
        [
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(scheduler_file),
        ],
        log,
    )
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        worker = _start(
            [
                "distributed.cli.dask_worker",
                "--scheduler-file",
                str(scheduler_file),
                "--nworkers",
                "1",
                "--nthreads",
                "1",
                "--no-dashboard",
            ],
            log,
        )
        campaign = tmp_path / "small.yaml"
        campaign.write_text(
            yaml.safe_dump(
                {
                    "name": "on_a_cluster",
                    "base": str(data_path("test_cases") / "turn_085_left.yaml"),
                    "path": {"corner": {"turn_deg": 0, "leg_in": 1.0, "leg_out": 1.0}},
                    # short runs (8 s at 0.3 m/s): 30 deg reaches the goal, 120 deg reverses
                    "axes": {
                        "path.corner.turn_deg": {"values": [30.0, 120.0]},
                        "controller.speed": {"values": [0.3]},
                        "duration": {"values": [8.0]},
                    },
                    "fidelity": ["mujoco-ideal"],
                }
            )
        )

        def no_local_cluster(*args, **kwargs):
            raise AssertionError("--scheduler must not start a LocalCluster")

        monkeypatch.setattr(distributed, "LocalCluster", no_local_cluster)
        out = tmp_path / "out"
        target = tmp_path / "rows.json"
        # exit 1: the reversed run fails the campaign's expect (the goal)
        assert main(["sweep", str(campaign), "--scheduler", address, "--out", str(out), "--json", str(target)]) == 1
        rows = json.loads(target.read_text())
        assert [r["outcome"] for r in rows] == ["goal", "reversed@1"]
        assert all(r["engine"] == "scalar" and r["fidelity"] == "mujoco-ideal" for r in rows)
        # the worker's run is the run this process makes of the same scenario
        journal = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
        assert len(journal) == 2
        from harness.campaign.spec import load_campaign

        spec = load_campaign(campaign)
        here = run_case(parse_case(dict(spec.scenario(1, spec.points()[1]).data)), "mujoco-ideal")
        assert rows[1]["max_path_distance"] == here.metrics.max_path_distance
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
        for proc in (worker, scheduler):
            if proc is not None:
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
        log.close()
