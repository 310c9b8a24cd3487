"""The outcomes of every shipped case, campaign and falsification, as the command line reports
them: a snapshot to hold a change of the harness's internals against.

    python tests/outcomes.py snapshot OUT.json [--quick]   # --quick: the kinematic level only
    python tests/outcomes.py compare OLD.json[.gz] NEW.json

`tests/data/outcomes_before.json.gz` is the snapshot of the tree before the layers were
redrawn (every level, campaign and falsification); `tests/test_outcomes.py` holds a part of it
against the tree as it is, `TFL_OUTCOMES_FULL=1` all of it.

Outcomes (verdicts, directions, goal, a campaign row's outcome, a search's result) must be
equal; the numbers beside them (deviations, margins, robustness) equal to 1e-9 relative.
Everything goes through the command line's JSON, so the snapshot does not depend on how the
package is laid out inside.
"""

from __future__ import annotations

import gzip
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Campaigns on the kinematic level alone (the others run MuJoCo on Dask: a minute each).
QUICK_CAMPAIGNS = ("corner_map", "corner_map_strategies", "missed_frontier", "missed_frontier_zigzag", "heading_offset")
FALSIFY_BUDGET = 25
#: The level whose model was recalibrated against the Kobuki's published measurements after the
#: snapshot (latency, gyro scale error and resolution: docs/field-model.md); its verdicts are
#: restated in the case files, each with its reason, so its runs are not held to the snapshot.
RECALIBRATED = "mujoco-field"
RELATIVE = 1e-9


def _cli(*args: str, out: Path) -> object:
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from harness.cli.main import main; sys.exit(main())", *args, "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"tfl-harness {' '.join(args)}: exit {proc.returncode}: {proc.stderr.strip()[-2000:]}")
    return json.loads(out.read_text())


def _run_outcome(run: dict) -> dict:
    return {
        "passed": run["passed"],
        "goal_reached": run["goal_reached"],
        "directions": [s["direction"] for s in run["segments"]],
        "criteria": {c["name"]: [c["passed"], c["actual"], c["margin"]] for c in run["criteria"]},
        "max_deviation": run["max_deviation"],
        "max_path_distance": run["max_path_distance"],
        "time_to_goal": run["time_to_goal"],
        "seeds": [[s["seed"], s["passed"], s["directions"]] for s in run.get("seeds", [])],
    }


def _row_outcome(row: dict) -> dict:
    keep = ("outcome", "goal_reached", "directions", "passed", "max_deviation", "max_path_distance", "error")
    return {k: row.get(k) for k in keep if k in row}


def snapshot(quick: bool, campaigns: tuple[str, ...] | None = None, falsifications: tuple[str, ...] | None = None) -> dict:
    """The outcomes: `quick`, the kinematic level only (cases, and campaigns of QUICK_CAMPAIGNS);
    `campaigns`, `falsifications`: only those (file stems), where given."""
    out: dict = {"cases": {}, "campaigns": {}, "falsifications": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        suite = ["suite", str(ROOT / "test_cases")] + (["--fidelity", "kinematic"] if quick else [])
        for run in _cli(*suite, out=tmp / "suite.json"):
            out["cases"][f"{run['scenario']}[{run['fidelity']},{run['controller']}]"] = _run_outcome(run)
        for path in sorted((ROOT / "campaigns").glob("*.yaml")):
            if (quick and path.stem not in QUICK_CAMPAIGNS) or (campaigns is not None and path.stem not in campaigns):
                continue
            rows = _cli("sweep", str(path), "--out", str(tmp / path.stem), out=tmp / f"{path.stem}.json")
            out["campaigns"][path.stem] = {
                f"{r['index']}[{r.get('fidelity', r.get('level'))},{r['controller']}]": _row_outcome(r) for r in rows
            }
        for path in sorted((ROOT / "falsification").glob("*.yaml")):
            if falsifications is not None and path.stem not in falsifications:
                continue
            res = _cli(
                "falsify", str(path), "--budget", str(FALSIFY_BUDGET), "--seed", "0", "--out", str(tmp / "f"), out=tmp / "f.json"
            )
            out["falsifications"][path.stem] = {
                "falsified": res["falsified"],
                "evaluations": res["evaluations"],
                "min_robustness": res["min_robustness"],
                "history": [h["robustness"] for h in res["history"]],
            }
    return out


def load(path: Path) -> dict:
    """A snapshot file, gzipped (`.gz`) or not."""
    raw = gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()
    return json.loads(raw)


def differences(old, new, where: str = "") -> list[str]:
    """Where `new` differs from `old`: booleans, strings and structure exactly, numbers to RELATIVE."""
    if isinstance(old, dict) and isinstance(new, dict):
        found = [f"{where}.{k}: only in the old snapshot" for k in old.keys() - new.keys()]
        found += [f"{where}.{k}: only in the new snapshot" for k in new.keys() - old.keys()]
        for k in sorted(old.keys() & new.keys()):
            found += differences(old[k], new[k], f"{where}.{k}")
        return found
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return [f"{where}: {len(old)} items, now {len(new)}"]
        return [d for i, (a, b) in enumerate(zip(old, new)) for d in differences(a, b, f"{where}[{i}]")]
    numbers = (int, float)
    if isinstance(old, numbers) and isinstance(new, numbers) and not isinstance(old, bool) and not isinstance(new, bool):
        if old == new or (math.isnan(old) and math.isnan(new)):
            return []
        if math.isclose(old, new, rel_tol=RELATIVE, abs_tol=1e-12):
            return []
        return [f"{where}: {old!r}, now {new!r}"]
    return [] if old == new else [f"{where}: {old!r}, now {new!r}"]


def select(
    snap: dict, quick: bool, campaigns: tuple[str, ...] | None = None, falsifications: tuple[str, ...] | None = None
) -> dict:
    """The part of a snapshot that `snapshot(quick, campaigns, falsifications)` makes and that
    must not change: mujoco-field's runs are left out (RECALIBRATED)."""
    return {
        "cases": {k: v for k, v in snap["cases"].items() if (not quick or "[kinematic," in k) and f"[{RECALIBRATED}," not in k},
        "campaigns": {
            k: {row: outcome for row, outcome in v.items() if f"[{RECALIBRATED}," not in row}
            for k, v in snap["campaigns"].items()
            if (not quick or k in QUICK_CAMPAIGNS) and (campaigns is None or k in campaigns)
        },
        "falsifications": {k: v for k, v in snap["falsifications"].items() if falsifications is None or k in falsifications},
    }


def main(argv: list[str]) -> int:
    if argv[:1] == ["snapshot"]:
        Path(argv[1]).write_text(json.dumps(snapshot("--quick" in argv), indent=1, sort_keys=True) + "\n")
        return 0
    if argv[:1] == ["compare"]:
        old, new = (load(Path(p)) for p in argv[1:3])
        quick = all("[kinematic," in k for k in new["cases"])
        part = (quick, tuple(new["campaigns"]), tuple(new["falsifications"]))
        found = differences(select(old, *part), select(new, *part))
        print("\n".join(found) or "the same outcomes")
        return 1 if found else 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
