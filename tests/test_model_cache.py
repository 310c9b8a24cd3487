"""The MuJoCo plants' per-process cache (compiled models, poses at rest) and a shared Dask session.

A run made with the cache warm (the model compiled and the robot settled by an earlier run of
the same options) is the run made from nothing, bit for bit; a session that borrows another's
client leaves it running when it closes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import harness.plants.mujoco as mp
from harness.cases.loader import load_case
from harness.paths import data_path
from harness.sim.cluster import DaskSession
from harness.sim.runner import run_case

CASE = data_path("test_cases") / "paper_fig7_kobuki_obtuse.yaml"


def _case(seed: int):
    case = load_case(CASE)
    plant = {k: v for k, v in case.plant.items() if k not in ("uncertain", "samples", "sample_seed")}
    return dataclasses.replace(case, plant={**plant, "seed": seed, "wheel_lag": 0.03})


def _arrays(result) -> list[np.ndarray]:
    t = result.trajectory
    return [t.t, t.x, t.y, t.theta, t.v, t.omega, t.measured, t.rest]


@pytest.mark.parametrize("fidelity", ["mujoco", "mujoco-field"])
def test_a_run_from_the_warm_cache_is_the_run_from_nothing(monkeypatch, fidelity):
    monkeypatch.setattr(mp, "MODELS", mp.ModelCache())
    cold = run_case(_case(3), fidelity)
    key = (mp.level_params(fidelity, _case(3).plant).model_options(), None)
    assert mp.MODELS.rest(*key) is not None  # the first run left its model and its rest pose
    warm = run_case(_case(3), fidelity)
    other_seed = run_case(_case(4), fidelity)  # the same model, settled once
    monkeypatch.setattr(mp, "MODELS", mp.ModelCache())
    fresh = run_case(_case(4), fidelity)
    for a, b in zip(_arrays(cold), _arrays(warm)):
        assert (a is None and b is None) or np.array_equal(a, b)
    for a, b in zip(_arrays(other_seed), _arrays(fresh)):
        assert (a is None and b is None) or np.array_equal(a, b)
    assert warm.as_dict() == cold.as_dict()
    assert other_seed.as_dict() == fresh.as_dict()


def test_the_cache_keeps_its_size_and_its_models_apart():
    cache = mp.ModelCache(size=2)
    a = cache.model(mp.km.ModelOptions(), None)
    assert cache.model(mp.km.ModelOptions(), None) is a
    b = cache.model(mp.km.ModelOptions(), 0.002)
    assert b is not a and b.opt.timestep == 0.002 and a.opt.timestep == 0.001
    cache.keep_rest(mp.km.ModelOptions(), None, (0.0,) * 7)
    cache.model(mp.km.ModelOptions(payload=1.0), None)  # the oldest (a) goes, its rest pose with it
    assert cache.rest(mp.km.ModelOptions(), None) is None
    assert cache.model(mp.km.ModelOptions(), None) is not a


class _Client:
    def __init__(self) -> None:
        self.closed = False
        self.cancelled: list = []

    def cancel(self, futures) -> None:
        self.cancelled += futures

    def close(self) -> None:
        self.closed = True


class _Owner(DaskSession):
    def start(self):
        if self.client is None:
            self.client = _Client()
        return self.client


class _Borrower(DaskSession):
    def __init__(self, shared) -> None:
        super().__init__(shared=shared)
        self.futures = ["f"]

    def pending(self):
        futures, self.futures = self.futures, []
        return futures


def test_a_shared_session_leaves_its_owner_running():
    owner = _Owner()
    borrower = _Borrower(owner)
    client = borrower.start()
    assert client is owner.start()
    borrower.close()
    assert client.cancelled == ["f"] and not client.closed  # its own work cancelled, the client kept
    assert _Borrower(owner).start() is client
    owner.close()
    assert client.closed
