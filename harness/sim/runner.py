"""The run loop: one plant, one controller back-end, one case; and the result it judges.

Per control step k (t = k * period): the controller sees the plant's measured pose, the
true pose, the pose seen and the command are recorded, observers are told, the plant
advances one period. The run ends at the case's duration, when the goal is reached, or when
a stop predicate from the core says why not (`run_case` asks `unreachable_stop` of a TFL run:
the active waypoint can no longer be reached, the robot would follow the line for ever; another
controller's run goes on to the duration or the goal).
`simulate` is the only loop of the harness; what else watches a run is an `Observer`.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from harness.backends import Controller, controller_of, is_tfl, make_controller, make_fmu_plant
from harness.cases.levels import MUJOCO_LEVELS, control_steps, is_stochastic
from harness.cases.loader import Case, check_level
from harness.core.metrics import (
    Criterion,
    RunMetrics,
    RunSteps,
    Trajectory,
    evaluate,
    judge,
    population_criteria,
    unreachable_stop,
)
from harness.plants import Plant, make_plant
from harness.sim import closed_loop, frames, population

Pose = tuple[float, float, float]
#: Runs cases elsewhere (a Dask cluster): (cases, fidelity, controller) -> their RunResults, in order.
RunsElsewhere = Callable[[Sequence[Case], str, str], Sequence["RunResult"]]
Command = tuple[float, float, int, bool, float]


@dataclass(frozen=True)
class RunResult:
    case: Case
    fidelity: str
    #: The controller that ran it (`python`, `fmu2`, `fmu3` for TFL, whichever engine made it: see
    #: `engine`; a contract controller's name).
    controller: str
    trajectory: Trajectory
    metrics: RunMetrics
    criteria: tuple[Criterion, ...]
    #: A population of seeds (`plant.seeds` on mujoco-field): each seed's own run, in seed
    #: order; then `trajectory` and `metrics` are the first seed's and `criteria` the population's.
    population: tuple[tuple[int, RunResult], ...] = ()
    #: A population of robots (`plant.uncertain`, `plant.samples` on mujoco-field): each robot
    #: and its run (population.Sample), in order; `trajectory` and `metrics` the first's, `criteria` the population's.
    samples: tuple[population.Sample, ...] = ()
    #: How it was computed: `scalar` (`simulate`) or `batch` (the batch engine, the Python controller's law in C).
    engine: str = "scalar"
    #: A population of robots on a level whose `per_fidelity` clears some of the case's criteria:
    #: their share of the robots, judged and reported, not asserted (`population.reported_dict`).
    reported: Mapping[str, Any] | None = None
    #: The MuJoCo levels' plant that ran it: `python` (the harness's own loop; every level's
    #: plant but these), `fmu` or `fmu3` (the Kobuki FMU, `--plant`).
    plant_backend: str = "python"

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.criteria)

    @property
    def robots(self) -> tuple[population.Sample, ...]:
        """A population's robots (`plant.uncertain` on mujoco-field), in order: each with its
        `index`, `seed`, `params`, `passed`, `criteria` and its own run (`result`); () for one run."""
        return self.samples

    @property
    def members(self) -> str:
        """'7 of 8 robots' (or '2 of 2 seeds'): the members of a population passing every criterion; '' for one run."""
        return population.members_text(self)

    def robots_dataframe(self):
        """One row per member of a population (robot or seed): its parameters, seed, verdict,
        outcome and each criterion's margin (pandas; the columns: `harness.sim.frames.robots_frame`)."""
        return frames.robots_frame(self)

    @property
    def final_pose(self) -> dict[str, float]:
        """The true pose at the last recorded step (at the goal, or at the end of the run)."""
        tr = self.trajectory
        return {"t": float(tr.t[-1]), "x": float(tr.x[-1]), "y": float(tr.y[-1]), "theta": float(tr.theta[-1])}

    def to_dataframe(self):
        """One row per control step: the pose, the command, the active segment and the STL
        signals (pandas; the columns: `harness.sim.frames.run_frame`); a population's every
        member's steps, indexed by (robot or seed, step)."""
        return frames.run_frame(self)

    def __repr__(self) -> str:
        return f"RunResult({frames.run_summary(self)})"

    def _repr_html_(self) -> str:
        return frames.run_html(self)

    def as_dict(self) -> dict[str, Any]:
        m = self.metrics
        return {
            "scenario": self.case.name,
            "source": self.case.source,
            "fidelity": self.fidelity,
            "controller": self.controller,
            "engine": self.engine,
            "plant_backend": self.plant_backend,
            "passed": self.passed,
            "members": self.members or None,
            "goal_reached": m.goal_reached,
            "time_to_goal": m.time_to_goal,
            "max_deviation": m.max_deviation,
            "max_path_distance": m.max_path_distance,
            "waypoints_entered": m.waypoints_entered,
            "first_waypoint_not_entered": m.first_waypoint_not_entered,
            "stopped": m.stop_reason,
            "distance": m.distance,
            "duration": m.duration,
            "final_pose": self.final_pose,
            "coast": self.coast_dict(),
            "segments": [s.as_dict() for s in m.segments],
            "criteria": population.criteria_dicts(self.criteria, self.samples, self.case, self.fidelity),
            "uncertainty": population.uncertainty_dict(self.case, self.samples),
            "population": population.population_dict(self.case, self.fidelity, self.samples),
            "reported": self.reported,
            "samples": [s.as_dict() for s in self.samples],
            "seeds": [{"seed": seed, **r.member_dict()} for seed, r in self.population],
        }

    def coast_dict(self) -> dict[str, Any] | None:
        """After the stop at the goal: the distance and time to rest, whether it came to rest, the
        pose at rest and its true distance from the last waypoint (None: the goal was not reached)."""
        m, tr = self.metrics, self.trajectory
        if m.coast_distance is None:
            return None
        if tr.rest is not None and len(tr.rest):
            t, x, y, theta = (float(v) for v in tr.rest[-1, :4])
        else:
            k = tr.goal_step
            t, x, y, theta = float(tr.t[k]), float(tr.x[k]), float(tr.y[k]), float(tr.theta[k])
        return {
            "simulated": tr.rest is not None,
            "distance": m.coast_distance,
            "duration": m.coast_duration,
            "at_rest": True if tr.rest is None else bool(tr.at_rest),
            "rest_pose": {"t": t, "x": x, "y": y, "theta": theta},
            "goal_distance_at_rest": m.goal_distance_at_rest,
        }

    def member_dict(self) -> dict[str, Any]:
        """This run as one member of a population (a seed's, a robot's) in the JSON: its verdict,
        goal, directions, distance to the path, segments and criteria."""
        m = self.metrics
        return {
            "passed": self.passed,
            "goal_reached": m.goal_reached,
            "directions": [s.direction for s in m.segments],
            "max_path_distance": m.max_path_distance,
            "segments": [s.as_dict() for s in m.segments],
            "criteria": [c.as_dict() for c in self.criteria],
        }


class Observer:
    """A hook into the run loop: told of the start, of every control step, and of the end.

    Recorders, renderers and the FMU clock check subclass it and override what they need;
    the loop itself records the trajectory, so an observer only adds to it.
    """

    def start(self, plant: Plant, controller: Controller) -> None:
        """Before the first step, after both were reset."""

    def step(self, k: int, pose: Pose, measured: Pose, command: Command) -> None:
        """Control step k (t = k * period): the true pose, the pose the controller saw, and its
        output (v, omega, active segment, goal reached, xi1), before the plant advances."""

    def finish(self, trajectory: Trajectory) -> None:
        """After the last step, with the recorded trajectory."""


#: A stop predicate: (active segment, pose seen) -> why the run must end now, or None. It may
#: carry `candidates(active, x, y)` (arrays of steps -> the indexes of those at which it may
#: give a reason, in order): then `simulate` may ask it about a block of steps at once.
StopPredicate = Callable[[int, float, float, float], "str | None"]

#: Steps whose stop predicate `run_case` asks about at once on the kinematic level (see `simulate`).
STOP_BLOCK = 1024


def simulate(
    plant: Plant,
    controller: Controller,
    duration: float,
    observers: Sequence[Observer] = (),
    stop: StopPredicate | None = None,
    stop_block: int = 1,
) -> Trajectory:
    """Close the loop for `duration` seconds (or until the goal, or until `stop` gives a reason),
    recording every control step.

    The one run loop of the harness: every run (the suite, back-to-back, Cross-Check export,
    videos) goes through it; `observers` see each step.

    `stop` is asked at every step, in order, until it gives a reason; with `stop_block` > 1, no
    observer, a plant that does not estimate its pose and a predicate with `candidates`, it is
    asked every `stop_block` steps about those steps at once, and only at its candidates: the
    same first step, reason and trajectory, but the plant and the controller may have run up to
    `stop_block` - 1 steps past it (an error they raise there is not the run's). Asking at every
    step was 8-11 % of a kinematic run; past a stop, a MuJoCo level would lose more than that.
    """
    period = plant.control_period
    controller_period = getattr(controller, "period", period)
    if controller_period != period:
        raise ValueError(f"the controller steps by {controller_period!r} s but the plant by {period!r} s")
    n_steps = control_steps(duration, period)
    x, y, th = plant.reset()
    controller.reset()
    estimates = bool(getattr(plant, "estimates_pose", False))
    measure, control, advance = plant.measure, controller.step, plant.step
    for obs in observers:
        obs.start(plant, controller)
    notify = [obs.step for obs in observers]
    blocks = None
    if stop is not None and stop_block > 1 and not notify and not estimates and hasattr(stop, "candidates"):
        blocks = _StopBlocks(stop, n_steps + 1)
    ask = stop if blocks is None else None  # asked at every step
    due = -1 if blocks is None else stop_block - 1  # the step after which the block up to it is asked about
    # One list per signal, each number stored in place (preallocated: cheaper than appending,
    # than lists of tuples, which wake the cyclic garbage collector, or than numpy arrays
    # filled in place); None marks a step not recorded. xi1 is not recorded
    # (Trajectory.cross_track recomputes it exactly).
    size = n_steps + 1
    if closed_loop.runs_in_c(plant, controller, observers, stop):
        # the same steps in C (the Python TFL's law is the C core's, bit for bit)
        return _closed_in_c(plant, controller, size, stop)
    xs, ys, ths, vs, ws, acts = [None] * size, [None] * size, [None] * size, [None] * size, [None] * size, [None] * size
    seen = []
    n = size
    goal_step = None
    stop_reason = None
    hit = None  # with blocks: (step, reason) where the stop predicate gave one
    try:
        for k in range(size):
            if estimates:
                mx, my, mth = measure()
                seen.append((mx, my, mth))
            else:  # the plant's measure() is the true pose (Plant.estimates_pose)
                mx, my, mth = x, y, th
            v, w, act, goal, xi1 = control(mx, my, mth)
            xs[k] = x
            ys[k] = y
            ths[k] = th
            vs[k] = v
            ws[k] = w
            acts[k] = act
            if notify:
                for hook in notify:
                    hook(k, (x, y, th), (mx, my, mth), (v, w, act, goal, xi1))
            if goal:
                goal_step = k
                n = k + 1
                break
            if ask is not None:
                stop_reason = ask(act, mx, my, mth)
                if stop_reason is not None:
                    stop_reason = stop_message(k, period, stop_reason)
                    n = k + 1
                    break
            elif k == due:
                due += stop_block
                hit = blocks.ask(acts, xs, ys, ths, k + 1)
                if hit is not None:
                    break
            if k < n_steps:
                x, y, th = advance(v, w)
    except Exception:
        if blocks is None:
            raise
        # Past a stop, where the step-by-step order never got: the stop ends the run, not the error.
        hit = blocks.ask(acts, xs, ys, ths, k + 1 if acts[k] is not None else k)
        if hit is None:
            raise
    else:
        if blocks is not None and hit is None:  # the steps after the last block (the goal's is not asked about)
            hit = blocks.ask(acts, xs, ys, ths, k if goal_step is not None else k + 1)
    if hit is not None:
        last, reason = hit
        stop_reason = stop_message(last, period, reason)
        goal_step = None
        n = last + 1
    if blocks is not None:
        x_, y_, active = blocks.arrays(acts, xs, ys, n)
    else:
        x_, y_, active = _array(xs, "d", n), _array(ys, "d", n), _array(acts, "q", n)
    rows = closed_loop.Rows(
        x_,
        y_,
        _array(ths, "d", n),
        _array(vs, "d", n),
        _array(ws, "d", n),
        active,
        np.array(seen[:n], dtype=float).reshape(n, 3) if estimates else None,
        n,
        goal_step,
        None,
    )
    return _trajectory(plant, controller, observers, rows, stop_reason)


def _closed_in_c(plant: Plant, controller: Controller, size: int, stop: StopPredicate | None) -> Trajectory:
    """`simulate`'s loop run by `closed_loop.run_rows`: the same rows, the same trajectory."""
    rows = closed_loop.run_rows(plant, controller, size, stop)
    stop_reason = None if rows.stop is None else stop_message(rows.stop[0], plant.control_period, rows.stop[1])
    return _trajectory(plant, controller, (), rows, stop_reason)


def _trajectory(plant: Plant, controller: Controller, observers: Sequence[Observer], rows, stop_reason: str | None) -> Trajectory:
    """The Trajectory of a loop's rows (`closed_loop.Rows`, from either loop): the coast to rest
    after a stop at the goal, a contract controller's reports, the observers told."""
    period = plant.control_period
    rest = at_rest = None
    if rows.goal_step is not None and hasattr(plant, "coast"):
        # the stop at the goal is a command like any other: the MuJoCo robot coasts to rest
        rest, at_rest = plant.coast(rows.goal_step * period)
    traj = Trajectory(
        period=period,
        t=np.arange(rows.n) * period,
        x=rows.x,
        y=rows.y,
        theta=rows.theta,
        v=rows.v,
        omega=rows.omega,
        active=rows.active,
        goal_step=rows.goal_step,
        measured=rows.seen,
        stop_reason=stop_reason,
        rest=rest,
        at_rest=at_rest,
    )
    reports = getattr(controller, "reports", None)  # a contract controller's own active segment and reason
    if reports is not None:
        traj = replace(traj, **dict(zip(("reported_segment", "reason"), reports(rows.n))))
    for obs in observers:
        obs.finish(traj)
    return traj


class _StopBlocks:
    """`simulate`'s stop predicate asked about blocks of steps: numpy copies of the steps' active
    segment and (x, y) so far, which become the trajectory's."""

    def __init__(self, stop: StopPredicate, size: int) -> None:
        self.stop = stop
        self.active = np.empty(size, dtype=np.int64)
        self.x = np.empty(size)
        self.y = np.empty(size)
        self.checked = 0  # the steps before it have been asked about

    def _copy(self, acts: list, xs: list, ys: list, hi: int) -> None:
        lo = self.checked
        if hi > lo:
            _pack(self.active, lo, "q", acts[lo:hi])
            _pack(self.x, lo, "d", xs[lo:hi])
            _pack(self.y, lo, "d", ys[lo:hi])

    def ask(self, acts: list, xs: list, ys: list, ths: list, hi: int) -> tuple[int, str] | None:
        """(step, reason) of the first step from the last asked about to hi - 1 at which the
        predicate gives a reason, or None: it is asked only at its candidates among them."""
        lo = self.checked
        if hi <= lo:
            return None
        self._copy(acts, xs, ys, hi)
        self.checked = hi
        chosen = self.stop.candidates(self.active[lo:hi], self.x[lo:hi], self.y[lo:hi])  # type: ignore[attr-defined]
        for j in chosen.tolist():
            k = lo + j
            reason = self.stop(acts[k], xs[k], ys[k], ths[k])
            if reason is not None:
                return k, reason
        return None

    def arrays(self, acts: list, xs: list, ys: list, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, y and the active segment of steps 0 .. n - 1 (asked about or not)."""
        self._copy(acts, xs, ys, n)
        return self.x[:n], self.y[:n], self.active[:n]


def _pack(out: np.ndarray, at: int, code: str, values: list) -> None:
    """out[at : at + len(values)] = values, each number's bits copied (see `_array`)."""
    struct.pack_into(f"{len(values)}{code}", out, at * out.itemsize, *values)


def _array(values: list, code: str, n: int) -> np.ndarray:
    """np.array(values[:n]) of float64 (`code` "d") or int64 ("q"), the same array (each
    number's bits copied): struct packs a list of Python numbers straight into it, 2 times
    faster than np.fromiter and 3 times faster than np.array (10 % of a kinematic run)."""
    out = np.empty(n, dtype=np.float64 if code == "d" else np.int64)
    _pack(out, 0, code, values[:n])
    return out


def run_case(
    case: Case,
    fidelity: str = "kinematic",
    controller: str | None = None,
    observers: Sequence[Observer] = (),
    fmu_directory: Path | None = None,
    executor: RunsElsewhere | None = None,
    physics_step: float | None = None,
    plant: str = "python",
    on_member: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Run `case` on fidelity level `fidelity` with controller `controller` (a name,
    `harness.backends`; None: the case's own), and judge it. `physics_step`: a MuJoCo level's
    physics time step, s, in place of the model's 1 ms (one run; the calculation verification).

    The controller steps at the plant's control period (mujoco-field's 50 Hz, say), not
    necessarily the case's `controller.period`. `fmu_directory`: where the FMU back-ends find
    their FMUs (default: `harness.fmu.build.fmu_dir()`). A case with `plant.seeds` runs each
    seed on mujoco-field and is judged over them (`observers` see the first seed's run); one
    with `plant.uncertain` each of its robots (sim.population), on `executor` where given and
    nothing observes the run (else here: `observers` see the first robot's run). `plant`: the
    MuJoCo levels' plant, the harness's own loop (`python`) or the Kobuki FMU (`fmu`: FMI 2.0,
    `fmu3`: FMI 3.0); the kinematic level keeps its own. `on_member(done, total)` is told as each
    member of a population run here ends (a progress bar)."""
    check_level(case, fidelity)  # the loader checked the case's own levels; --fidelity may name another
    controller = controller_of(case, controller)
    robots = population.robots_of(case, fidelity)
    if robots:
        cases = [population.robot_case(case, r) for r in robots]
        if executor is not None and not observers and plant == "python":  # observers watch a run here: then every robot runs here
            results = list(executor(cases, fidelity, controller))
        else:
            watched = [observers] + [()] * (len(cases) - 1)
            results = []
            for c, obs in zip(cases, watched):
                results.append(run_case(c, fidelity, controller, obs, fmu_directory, plant=plant))
                if on_member is not None:
                    on_member(len(results), len(cases))
        samples = tuple(population.Sample(r, res) for r, res in zip(robots, results))
        criteria = population.population_of(case, fidelity, samples)
        reported = population.reported_dict(case, fidelity, samples, lambda run, expect: reported_criteria(case, expect, run))
        first = results[0]
        return RunResult(
            case,
            fidelity,
            controller,
            first.trajectory,
            first.metrics,
            tuple(criteria),
            samples=samples,
            reported=reported,
            plant_backend=first.plant_backend,
        )
    seeds = population_seeds(case, fidelity)
    if seeds:
        plant_of = {k: v for k, v in case.plant.items() if k != "seeds"}
        members = []
        for seed, obs in zip(seeds, [observers] + [()] * (len(seeds) - 1)):
            seeded = replace(case, plant={**plant_of, "seed": seed})
            members.append((seed, run_case(seeded, fidelity, controller, obs, fmu_directory, plant=plant)))
            if on_member is not None:
                on_member(len(members), len(seeds))
        runs = tuple(members)
        fraction = case.expectation_for(fidelity).seed_fraction or 1.0
        criteria = population_criteria([r.criteria for _, r in runs], fraction)
        first = runs[0][1]
        return RunResult(
            case, fidelity, controller, first.trajectory, first.metrics, tuple(criteria), runs, plant_backend=first.plant_backend
        )
    backend = "python" if fidelity not in MUJOCO_LEVELS else plant
    if backend == "python":
        robot = make_plant(case, fidelity, physics_step)
    else:
        robot = make_fmu_plant(case, fidelity, plant, fmu_directory)
    try:
        stepper = make_controller(case, controller, robot.control_period, fmu_directory)
        try:
            stop = case_stop(case) if is_tfl(case, controller) else None  # TFL's own: it knows the law's gains
            traj = simulate(robot, stepper, case.duration, observers, stop, stop_block_of(fidelity))
        finally:
            stepper.close()
    finally:
        robot.close()
    return replace(judged(case, fidelity, controller, traj), plant_backend=backend)


def stop_message(k: int, period: float, reason: str) -> str:
    """What a run stopped at control step k by a stop predicate says."""
    return f"stopped at t = {k * period:.6g} s: {reason}"


def stop_block_of(fidelity: str) -> int:
    """How many steps `run_case` has the stop predicate asked about at once on `fidelity`
    (`simulate`'s `stop_block`): STOP_BLOCK on the kinematic level, whose steps are cheap, one
    on the MuJoCo levels, where running past a stop would cost more than asking at every step."""
    return 1 if fidelity in MUJOCO_LEVELS else STOP_BLOCK


def case_stop(case: Case) -> StopPredicate:
    """The stop predicate every run of `case` uses: its active waypoint has become unreachable."""
    p = case.controller
    return unreachable_stop(case.segments, p.switch_radius, p.k1, p.k2)


def judged(
    case: Case, fidelity: str, controller: str, traj: Trajectory, steps: RunSteps | None = None, engine: str = "scalar"
) -> RunResult:
    """The result of trajectory `traj` of `case`: its metrics and criteria (any engine's run, named
    by `engine`; `steps`: its per-step reductions where the engine computed them, see `metrics.RunSteps`)."""
    metrics = evaluate(
        case.segments, traj, case.controller.switch_radius, steps, tfl=engine == "batch" or is_tfl(case, controller)
    )
    expectation = case.expectation_for(fidelity)
    criteria = judge(expectation, metrics, case.controller.speed)
    if expectation.stl:
        criteria += requirement_criteria(case, expectation.stl, traj)
    return RunResult(case, fidelity, controller, traj, metrics, tuple(criteria), engine=engine)


def population_seeds(case: Case, fidelity: str) -> tuple[int, ...]:
    """The seeds a case is judged over on `fidelity`: 0 .. N-1 for `plant.seeds: N`, those listed
    for `plant.seeds: [..]` (one robot's, `cases.uncertainty.seed_of`), on the stochastic level
    (mujoco-field); none otherwise (one run)."""
    n = case.plant.get("seeds")
    if n is None or not is_stochastic(fidelity):
        return ()
    return tuple(int(s) for s in n) if isinstance(n, (list, tuple)) else tuple(range(int(n)))


def reported_criteria(case: Case, expectation, run: RunResult) -> tuple[list[Criterion], dict[str, str]]:
    """A run judged by `expectation` (`Case.reported_for`'s: criteria its level does not assert),
    and why each STL formula the run cannot judge was not (a time bound the level's period does
    not suit, a robustness the run leaves undefined): a level may clear a formula for just that,
    and a criterion it does not assert must not end its run."""
    from harness.errors import CaseError

    criteria = judge(expectation, run.metrics, case.controller.speed)
    errors = {}
    for key, formula in expectation.stl or ():
        try:
            criteria += requirement_criteria(case, ((key, formula),), run.trajectory)
        except CaseError as exc:
            errors[f"stl.{key}"] = exc.message
    return criteria, errors


def requirement_criteria(case: Case, formulas, traj: Trajectory) -> list[Criterion]:
    """The STL criteria of `formulas` ((key, formula) pairs) on `traj`, sampled at its period.

    A formula the level's period does not suit (a time bound that is not a whole number of
    its control periods, as at mujoco-field's 50 Hz) is bad input: CaseError naming the key;
    so is one whose robustness the run leaves undefined (a division by a signal that reaches
    zero), with the time of the first undefined sample."""
    from harness.core.signals import run_signals
    from harness.errors import CaseError
    from harness.requirements.stl import FormulaError, UndefinedRobustness, stl_criterion

    signals = run_signals(case.segments, traj)
    out = []
    for key, formula in formulas:
        try:
            out.append(stl_criterion(key, formula, signals, traj.period))
        except UndefinedRobustness as exc:  # the run cannot judge it: an error of the requirement, on every command
            raise CaseError(case.source, f"expect.stl.{key}", str(exc)) from None
        except FormulaError as exc:
            raise CaseError(case.source, f"expect.stl.{key}", f"at a control period of {traj.period:g} s: {exc}") from None
    return out
