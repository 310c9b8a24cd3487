"""The HTML report of a command (`--report DIR`): a folder that opens from the file system.

`DIR/index.html` is the summary (per level and controller: passed / failed and the failing
criteria; one row per run with each failing criterion's worst moment), then the runs: inline
for a few, else one page each under `DIR/runs/`. Every script, style and figure is inside
DIR: `assets/plotly.min.js` (one copy, from the plotly package), `assets/report.js` (draws
the figures, sorts and filters the tables), `assets/report.css`; figures are JSON inside the
pages, images beside them. Nothing is fetched from a network, so the folder works as a CI
artifact and from a laptop alike.

Templates are Jinja2 (`templates/`, autoescaped). The folder is built under a hidden temporary
name beside DIR and renamed onto it when whole, so DIR is a whole report or not there. Its
`manifest.json` lists every file the report wrote with its SHA-256 (and the inputs, versions and
time: `harness.provenance`): a DIR is replaced only when
it is empty or holds exactly what its manifest lists, unchanged (`check_target`); anything else
in it (a file of the user's, an edited page, another output of the command) is refused in one
line, before any run.
"""

from __future__ import annotations

import json
import math
import os
import secrets
import shutil
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2

from harness._version import __version__
from harness.backends import fmu_files
from harness.cases.levels import MUJOCO_LEVELS
from harness.errors import HarnessError
from harness.output import figures as F
from harness.output.report import fmt, member_text, result_text, run_lengths, shown_member, tightest, value_text
from harness.provenance import MANIFEST, digest, manifest, manifest_text, mjcf_model
from harness.provenance import inputs as provenance_inputs
from harness.requirements.explain import robustness_trace
from harness.sim import population
from harness.sim.diagnose import per_formula, worst_moments

# `MANIFEST` (harness.provenance), in every report folder, lists what the report wrote (each
# file's SHA-256): what a later report may replace, and nothing else.
#: What reports of earlier versions left instead of a manifest (they are refused: no list of their files).
OLD_MARKER = ".tfl-harness-report"
ASSETS = Path(__file__).parent / "assets"
TEMPLATES = Path(__file__).parent / "templates"
#: At most this many runs are drawn inline in index.html; more get a page each.
INLINE_RUNS = 6


def plotly_js() -> Path:
    """plotly.js as the plotly package ships it (minified, self-contained)."""
    import plotly  # only for the path of its bundled plotly.min.js (the report writes no figure with it)

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise HarnessError(f"plotly.js is missing from the plotly package ({path}); reinstall plotly")
    return path


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        autoescape=jinja2.select_autoescape(["html"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def _json(fig: Mapping[str, Any]) -> str:
    # inside <script type="application/json"> the HTML parser reacts to "</script", "<!--" and
    # "<script" (the last two keep the element open past its end tag): no "<", ">" or "&" there,
    # each written as the JSON escape that reads back the same
    text = json.dumps(fig, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def safe_name(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in text)


@dataclass
class Page:
    """One HTML page: its figures (id -> figure) in the order they are drawn."""

    figures: list[tuple[str, Mapping[str, Any]]] = field(default_factory=list)

    def add(self, prefix: str, fig: Mapping[str, Any]) -> str:
        fid = f"{safe_name(prefix)}-{len(self.figures)}"
        self.figures.append((fid, fig))
        return fid

    def scripts(self) -> list[dict[str, str]]:
        return [{"id": fid, "json": _json(fig)} for fid, fig in self.figures]


def _num(value: Any) -> str:
    return fmt(value) if value is not None else "-"


def _sort_key(value: Any) -> str:
    return "" if value is None or (isinstance(value, float) and not math.isfinite(value)) else repr(float(value))


def run_view(result, worst: Mapping[str, Any], page: Page, path_figure: bool = True, media: Mapping[str, Any] | None = None):
    """What the run section of the templates shows of one run (a runner.RunResult)."""
    seeds = [seed for seed, _ in result.population]
    samples = result.samples
    members = len(seeds) or len(samples)
    criteria, failed = [], []
    for c in result.criteria:
        w = worst.get(c.name)
        wr = population.worst_member(result, c.name)
        member = member_text(w)
        row = {
            "name": c.name,
            "expected": fmt(c.expected),
            "actual": fmt(c.actual),
            "margin": f"{c.margin:.4g}",
            "margin_raw": repr(float(c.margin)),
            "passed": c.passed,
            "held": population.held_text(population.nested(result.case, result.fidelity, samples, c.name))
            or (f"{round(c.fraction * members)}/{members}" if members and c.fraction is not None else ""),
            "worst_robot": f"{wr[0].label} ({fmt(wr[1].margin)})" if wr else "",
            "worst_t": f"{w['t']:.4g}" if w else "-",
            "worst_segment": str(w["segment"]) if w else "-",
            "worst_xy": f"({w['x']:.3f}, {w['y']:.3f})" if w else "-",
            "worst": (f"{member}: " if member else "") + (w["what"] if w else "-"),
        }
        criteria.append(row)
        if not c.passed:
            failed.append(row)
    m = result.metrics
    segments = []
    for s in m.segments:
        closest = "-"
        if s.closest_approach is not None:
            closest = f"{s.closest_approach:.4g} m ({s.closest_approach / s.switch_radius:.3g} r) at {s.closest_at:g} s"
        segments.append(
            {
                "index": s.index,
                "turn": _num(s.turn_angle_deg),
                "predicted": s.predicted_direction,
                "direction": s.direction,
                "max_dev": _num(s.max_deviation),
                "active_from": _num(s.activated_at),
                "closest": closest,
                "heading_margin": _num(s.heading_margin_deg),
            }
        )
    caption = f"waypoints entered in order: {m.waypoints_entered} of {len(m.segments)}"
    if m.first_waypoint_not_entered is not None:
        caption += f" (first not entered: waypoint {m.first_waypoint_not_entered})"
    caption += f"; largest distance to the path: {m.max_path_distance:.4g} m"
    shown = shown_member(result)
    if shown:
        caption += f"; segments, trajectory and plots of {shown}"
    tight = min(result.criteria, key=lambda c: c.margin, default=None)
    label = f"{result.case.name}-{result.fidelity}-{result.controller}"
    robustness = stl_traces(result)
    media = media or {}
    drawn = population.shown_members(result)
    return {
        "anchor": safe_name(label),
        "case": result.case.name,
        "fidelity": result.fidelity
        + (f", {population.seeds_text(seeds)}" if seeds else "")
        + (f", {len(samples)} robots" if samples else ""),
        "controller": result.controller,
        "engine": getattr(result, "engine", "scalar"),
        "passed": result.passed,
        "members": population.members_text(result),
        "rule": population.rule_text(result),
        "failing_members": failing_members(result),
        "settings": F.settings_text(result.case, result.fidelity, result.controller),
        "description": result.case.description,
        "reference": getattr(result.case, "reference", None),
        "criteria": criteria,
        "failed": failed,
        "seeds": seeds,
        "robots": robots_view(samples),
        "reported": reported_view(result),
        "tightest": f"{tight.name} (margin {tight.margin:.3g})" if tight else "",
        "stop": m.stop_reason,
        "segments": segments,
        "segments_caption": caption,
        "path_fig": page.add(label + "-path", members_path_figure([result], [worst])) if path_figure else None,
        "signals_fig": page.add(label + "-signals", F.signals_figure(result, worst, robustness, who=shown)),
        "drawn_caption": drawn_caption(result, drawn),
        "member_figs": [
            {
                "label": m.label,
                "passed": m.result.passed,
                "fig": page.add(
                    f"{label}-{m.label}-signals",
                    F.signals_figure(m.result, _single_worst(m.result), stl_traces(m.result), who=m.label),
                ),
            }
            for m in drawn
        ],
        "video": media.get("video"),
        "stills": media.get("stills", []),
    }


def _single_worst(result) -> dict[str, Any]:
    """The worst moments of one member's own run (its criteria judged alone)."""
    return {k: v for k, v in worst_moments(result).items() if v is not None}


def members_path_figure(results: Sequence, worst: Sequence[Mapping[str, Any]], title: str | None = None) -> dict[str, Any]:
    """The path figure of runs (`worst[i]`: the worst moments of `results[i]`); over a population,
    its first member beside the members `population.shown_members` picks (the worst member of each
    failing criterion, then the failing members), each named in the legend."""
    runs, marks, labels = [], {}, []
    for r, w in zip(results, worst):
        group = population.members(r)
        who = f"{r.fidelity} / {r.controller}"
        if group:  # the population's own run is its first member's; a worst moment belongs to its member
            first = group[0]
            marks[len(runs)] = {k: v for k, v in w.items() if v and v.get("seed") == first.tag["seed"]}
            runs.append(r)
            labels.append(f"{who}, {first.label} (the first)")
            for m in population.shown_members(r):
                marks[len(runs)] = _single_worst(m.result)
                runs.append(m.result)
                labels.append(f"{who}, {m.label}")
        else:
            marks[len(runs)] = w
            runs.append(r)
            labels.append(who)
    return F.path_figure(results[0].case, runs, marks, title=title, labels=labels)


def drawn_caption(result, drawn: Sequence) -> str:
    """What the path figure of a population draws, in words (and what it leaves out)."""
    group = population.members(result)
    if not group:
        return ""
    failing = [m for m in group if not m.result.passed]
    text = f"Drawn: {group[0].label} (the first)"
    if drawn:
        text += (
            ", and "
            + ", ".join(m.label for m in drawn)
            + " (the worst of each criterion failing on a member, then the failing ones)"
        )
    left = len(failing) - sum(not m.result.passed for m in drawn) - (not group[0].result.passed)
    text += f"; at most {population.SHOWN_MEMBERS} beside the first"
    if left > 0:
        text += f": {left} more failing not drawn (the table of the robots or seeds lists them)"
    return text + "."


def reported_view(result) -> dict[str, Any] | None:
    """The criteria a level clears, judged on its robots (`RunResult.reported`), for the template."""
    info = getattr(result, "reported", None)
    if not info:
        return None
    rows, caption = population.reported_rows(info)
    return {
        "level": info["level"],
        "why": info["why"],
        "rows": [{"name": name, "expected": expected, "held": held} for name, expected, held in rows],
        "caption": caption[0].upper() + caption[1:] + ".",
    }


def failing_members(result) -> list[dict[str, Any]]:
    """The members of a population that fail a criterion of their own: label and the criteria."""
    return [
        {"label": m.label, "criteria": ", ".join(c.name for c in m.result.criteria if not c.passed)}
        for m in population.members(result)
        if not m.result.passed
    ]


def robots_view(samples) -> dict[str, Any] | None:
    """The robots' table of a population (`plant.uncertain`): each robot's parameters and outcome."""
    if not samples:
        return None
    names = list(samples[0].robot.params)
    rows = []
    for s in samples:
        r = s.result
        rows.append(
            {
                "index": s.robot.index,
                "seed": s.robot.seed,
                "seeds": ", ".join(map(str, s.robot.seeds)) if len(s.robot.seeds) > 1 else "",
                "least_share": population.least_share(s) if len(s.robot.seeds) > 1 else "",
                "params": [value_text(s.robot.params[n]) for n in names],
                "passed": r.passed,
                "goal": fmt(r.metrics.goal_reached),
                "directions": ", ".join(seg.direction for seg in r.metrics.segments),
                "tightest": tightest([c.as_dict() for c in r.criteria]),
            }
        )
    held = sum(s.result.passed for s in samples)
    nested = population.seeds_per_robot(samples) > 1
    return {"names": names, "rows": rows, "nested": nested, "caption": f"{held} of {len(samples)} robots pass every criterion"}


def stl_traces(result) -> dict[str, Any]:
    """Each STL requirement's robustness over time (the formula monitored from each sample on)."""
    return per_formula(result, robustness_trace)


def run_row(result, worst: Mapping[str, Any], href: str | None) -> dict[str, Any]:
    """One row of the runs table: the run and its failing criteria with their worst moments."""
    failed = []
    for c in result.criteria:
        if c.passed:
            continue
        w = worst.get(c.name) or {}
        failed.append(
            {
                "name": c.name,
                "margin": f"{c.margin:.3g}",
                "worst_t": f"{w['t']:.4g}" if w else "",
                "worst_segment": str(w.get("segment", "")) if w else "",
                "what": (f"{member_text(w)}: " if member_text(w) else "") + w.get("what", "") if w else "",
            }
        )
    margins = [c.margin for c in result.criteria]
    m = result.metrics
    return {
        "case": result.case.name,
        "fidelity": result.fidelity,
        "controller": result.controller,
        "engine": getattr(result, "engine", "scalar"),
        "passed": result.passed,
        "result": result_text(result),
        "goal": fmt(m.goal_reached),
        "time_to_goal": _num(m.time_to_goal),
        "directions": run_lengths([s.direction for s in m.segments]),
        "min_margin": f"{min(margins):.3g}" if margins else "-",
        "min_margin_raw": _sort_key(min(margins)) if margins else "",
        "failed": failed,
        "error": "",
        "href": href,
    }


def bad_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """A run that could not be made (bad input) in the runs table."""
    return {
        "case": row.get("scenario", "?"),
        "fidelity": row.get("fidelity", "-"),
        "controller": row.get("controller", "-"),
        "engine": row.get("engine") or "-",
        "passed": False,
        "result": "BAD INPUT",
        "goal": "-",
        "time_to_goal": "-",
        "directions": "",
        "min_margin": "-",
        "min_margin_raw": "",
        "failed": [],
        "error": row.get("failed", ""),
        "href": None,
    }


def level_groups(results: Sequence, bad: Sequence[Mapping[str, Any]] = ()) -> list[dict[str, Any]]:
    """Per (fidelity, controller): runs, passed, failed, bad input, and the failing criteria counted."""
    groups: dict[tuple[str, str], dict[str, Any]] = {}
    for r in results:
        g = groups.setdefault((r.fidelity, r.controller), {"runs": 0, "passed": 0, "failed": 0, "bad": 0, "names": {}})
        g["runs"] += 1
        g["passed" if r.passed else "failed"] += 1
        for c in r.criteria:
            if not c.passed:
                g["names"][c.name] = g["names"].get(c.name, 0) + 1
    for row in bad:
        key = (row.get("fidelity", "-"), row.get("controller", "-"))
        g = groups.setdefault(key, {"runs": 0, "passed": 0, "failed": 0, "bad": 0, "names": {}})
        g["runs"] += 1
        g["bad"] += 1
    out = []
    for (fidelity, controller), g in groups.items():
        names = ", ".join(f"{n} ({k})" for n, k in sorted(g["names"].items(), key=lambda kv: (-kv[1], kv[0]))) or "-"
        out.append(
            {
                "fidelity": fidelity,
                "controller": controller,
                **{k: g[k] for k in ("runs", "passed", "failed", "bad")},
                "criteria": names,
            }
        )
    return out


def run_inputs(results: Sequence, plant: str | None = None) -> list[tuple[str, Any]]:
    """The (role, path) inputs of `results` (runner.RunResult) for a manifest: each case's file,
    the MJCF model when a MuJoCo level ran, the FMUs each run loaded (`--plant plant` too)."""
    out: list[tuple[str, Any]] = []
    for r in results:
        out.append(("case", r.case.source))
        if r.fidelity in MUJOCO_LEVELS:
            out.append(("mjcf", mjcf_model()))
        out += [("fmu", p) for p in fmu_files(r.case, r.controller, plant if r.fidelity in MUJOCO_LEVELS else None)]
    return out


def _manifest_files(target: Path) -> dict[str, str]:
    """The files (relative path -> SHA-256) the manifest of the report in `target` lists."""
    try:
        data = json.loads((target / MANIFEST).read_text(encoding="utf-8"))
        files = data["files"]
        if not (isinstance(files, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())):
            raise ValueError
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise HarnessError(
            f"--report {target}: {MANIFEST} is not the manifest of a tfl-harness report; choose another folder"
        ) from None
    return files


def check_target(target: str | Path) -> None:
    """HarnessError (one line) unless `target` may take a report: absent (its parent a folder),
    an empty folder, or a report whose folder holds exactly the files its manifest lists, each
    unchanged. A symbolic link is refused (the report would replace the link, not what it names)."""
    target = Path(target)
    if target.is_symlink():
        raise HarnessError(f"--report {target}: is a symbolic link; name the folder itself")
    if not target.exists():
        if not target.parent.is_dir():
            raise HarnessError(f"--report {target}: folder {str(target.parent)!r} does not exist")
        return
    if not target.is_dir():
        raise HarnessError(f"--report {target}: is a file, not a folder")
    try:
        # the top level only, until a manifest says this is a report: a folder of the user's
        # (their home, say) is refused without walking it
        top = sorted(target.iterdir())
        if not top:
            return
        if not (target / MANIFEST).is_file():
            if (target / OLD_MARKER).exists():
                raise HarnessError(
                    f"--report {target}: a report of an older tfl-harness, without {MANIFEST} to say which files it wrote; "
                    "remove it or choose another folder"
                )
            raise HarnessError(
                f"--report {target}: folder holds {top[0].name}, and is not a tfl-harness report (no {MANIFEST}); "
                "choose another folder"
            )
        entries = sorted(target.rglob("*"))
    except OSError as exc:
        raise HarnessError(f"--report {target}: cannot be listed: {exc.strerror or exc}") from None
    files = _manifest_files(target)
    parents = {str(Path(name).parent) for name in files} | {str(p) for name in files for p in Path(name).parents if str(p) != "."}
    for entry in entries:
        relative = entry.relative_to(target).as_posix()
        if relative == MANIFEST:
            continue
        if entry.is_dir() and not entry.is_symlink():
            if relative not in parents:
                raise HarnessError(f"--report {target}: holds {relative}/, which the report did not write; choose another folder")
            continue
        if relative not in files or entry.is_symlink() or not entry.is_file():
            raise HarnessError(f"--report {target}: holds {relative}, which the report did not write; choose another folder")
        if digest(entry) != files[relative]:
            raise HarnessError(f"--report {target}: {relative} was changed since the report wrote it; choose another folder")


def inside(path: str | Path, folder: str | Path) -> bool:
    """`path` is `folder` or lies under it (after symbolic links; either may not exist yet)."""
    try:
        p, f = Path(path).resolve(), Path(folder).resolve()
    except (OSError, RuntimeError):
        return False
    return p == f or f in p.parents


def report_refusal(target: str | Path) -> str | None:
    """Why `--report target` would be refused (`check_target`), or None: asked before a command
    runs anything, so that a long sweep is not made only to be refused."""
    try:
        check_target(target)
    except HarnessError as exc:
        return str(exc)
    return None


class ReportFolder:
    """A report being written: files go into a hidden folder beside `target`, renamed onto it by `commit`."""

    def __init__(self, target: str | Path) -> None:
        self.target = Path(target)
        check_target(self.target)
        self.tmp = self.target.parent / f".{self.target.name}.tmp-{secrets.token_hex(4)}"
        self.tmp.mkdir()
        try:
            (self.tmp / "assets").mkdir()
            shutil.copyfile(plotly_js(), self.tmp / "assets" / "plotly.min.js")
            for name in ("report.js", "report.css"):
                shutil.copyfile(ASSETS / name, self.tmp / "assets" / name)
        except BaseException:
            self.abort()
            raise
        self.env = _environment()
        #: The inputs the manifest hashes: (role, path) pairs (`harness.provenance.inputs`).
        self.inputs: list[tuple[str, Any]] = []

    def path(self, relative: str) -> Path:
        p = self.tmp / relative
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def copy(self, source: str | Path, relative: str) -> str:
        shutil.copyfile(source, self.path(relative))
        return relative

    def render(self, template: str, relative: str, page: Page, **context) -> None:
        depth = relative.count("/")
        text = self.env.get_template(template).render(root="../" * depth, version=__version__, figures=page.scripts(), **context)
        # a lone surrogate (YAML's "\ud800") has no UTF-8: written as the character reference
        # of U+FFFD, so the page keeps every other character and the writer never fails
        self.path(relative).write_bytes(text.encode("utf-8", errors="xmlcharrefreplace"))

    def write_manifest(self) -> None:
        files = {p.relative_to(self.tmp).as_posix(): digest(p) for p in sorted(self.tmp.rglob("*")) if p.is_file()}
        text = manifest_text(manifest(files, provenance_inputs(self.inputs)))
        (self.tmp / MANIFEST).write_text(text, encoding="ascii")

    def commit(self) -> Path:
        """The report renamed onto `target`, once `target` is checked again (it may have changed
        during the run): the older report there, and only it, is removed."""
        self.write_manifest()
        check_target(self.target)
        old = None
        if self.target.exists():
            old = self.target.parent / f".{self.target.name}.old-{secrets.token_hex(4)}"
            os.replace(self.target, old)
        try:
            os.replace(self.tmp, self.target)
        except BaseException:
            if old is not None:
                os.replace(old, self.target)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.target

    def abort(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)


def build(target: str | Path, fill: Callable[[ReportFolder], None], inputs: Iterable[tuple[str, Any]] = ()) -> Path:
    """Write a report into `target` with `fill(folder)`: whole or not at all, no temporary folder
    left; its manifest hashes `inputs` ((role, path) pairs) besides its files."""
    folder = ReportFolder(target)
    folder.inputs = list(inputs)
    try:
        fill(folder)
        return folder.commit()
    except BaseException:
        folder.abort()
        raise


def _headline(results: Sequence, bad: Sequence = ()) -> str:
    n = len(results) + len(bad)
    passed = sum(r.passed for r in results)
    text = f"{n} run{'s' if n != 1 else ''}: {passed} passed, {len(results) - passed} failed"
    return text + (f", {len(bad)} bad input" if bad else "")


def write_runs_report(
    target: str | Path,
    results: Sequence,
    worst: Sequence[Mapping[str, Any]],
    *,
    title: str,
    command: str,
    bad: Sequence[Mapping[str, Any]] = (),
    overview: bool = True,
    fidelity_panels: bool = False,
    media: Mapping[int, Mapping[str, Any]] | None = None,
    notes: Iterable[str] = (),
    inline: bool | None = None,
    comparison: Sequence | None = None,
    plant: str | None = None,
    inputs: Iterable[tuple[str, Any]] = (),
) -> Path:
    """The report of `run`, `suite` and `compare`: the runs (runner.RunResult) with their worst
    moments (`worst[i]` of `results[i]`, `sim.diagnose.worst_moments`); `bad`: rows of runs that
    could not be made. One case's runs get an overview path figure of every level (and, with
    `fidelity_panels`, compare's distances to kinematic); `comparison` (compare's rows,
    analysis.compare.LevelComparison) is its table, as the terminal prints it. The manifest hashes
    the runs' inputs (`run_inputs`, with the MuJoCo levels' `--plant plant`) and `inputs` besides."""
    media = media or {}
    inline = len(results) <= INLINE_RUNS if inline is None else inline

    def fill(folder: ReportFolder) -> None:
        index = Page()
        rows, sections = [], []
        for i, (r, w) in enumerate(zip(results, worst)):
            name = f"runs/{safe_name(f'{r.case.name}__{r.fidelity}__{r.controller}')}.html"
            if inline:
                sections.append(
                    run_view(r, w, index, path_figure=not overview or len(results) == 1, media=_media(folder, media.get(i), ""))
                )
                rows.append(run_row(r, w, f"#{sections[-1]['anchor']}"))
            else:
                page = Page()
                view = run_view(r, w, page, media=_media(folder, media.get(i), "../"))
                folder.render(
                    "run.html",
                    name,
                    page,
                    title=f"{r.case.name} · fidelity {r.fidelity} · controller {r.controller} · engine {r.engine}",
                    command=command,
                    verdict=r.passed,
                    run=view,
                )
                rows.append(run_row(r, w, name))
        rows += [bad_row(b) for b in bad]
        cases = {r.case.name for r in results}
        overview_fig = fidelity_fig = None
        if overview and len(cases) == 1 and results:
            case = results[0].case
            overview_fig = index.add("overview", members_path_figure(results, worst))
            if fidelity_panels:
                fidelity_fig = index.add("fidelity", F.fidelity_figure(case, results))
        passed = all(r.passed for r in results) and not bad
        folder.render(
            "runs.html",
            "index.html",
            index,
            title=title,
            command=command,
            verdict=passed,
            headline=_headline(results, bad),
            groups=level_groups(results, bad),
            runs=rows,
            notes=list(notes),
            sections=sections,
            overview_fig=overview_fig,
            overview_title="Every level's trajectory" if len(results) > 1 else "Path",
            fidelity_fig=fidelity_fig,
            comparison=comparison_view(comparison, results[0].case) if comparison else None,
        )

    return build(target, fill, [*inputs, *run_inputs(results, plant)])


def comparison_view(rows: Sequence, case) -> dict[str, Any]:
    """compare's table (each level against kinematic) and what it says of each changed outcome."""
    out, changed = [], []
    recorded = getattr(case, "expect_per_fidelity", {}) or {}
    for row in rows:
        reference = row.fidelity == "kinematic"
        out.append(
            {
                "fidelity": row.fidelity,
                "directions": run_lengths(row.directions),
                "goal": fmt(row.goal_reached),
                "time_to_goal": _num(row.time_to_goal),
                "max_dev": _num(row.max_deviation),
                "distance_time": _num(row.distance_time),
                "distance_arc": _num(row.distance_arc),
                "outcome": "-" if reference else ("CHANGED" if row.changes_outcome else "same"),
                "changed": row.changes_outcome,
                "passed": row.passed,
            }
        )
        if row.changes_outcome:
            where = "not recorded in the case: a finding"
            if row.fidelity in recorded:
                where = "recorded in the case's expect.per_fidelity"
            what = f"{', '.join(row.directions)}; goal {fmt(row.goal_reached)}"
            changed.append(f"{row.fidelity} changes the outcome ({what}): {where}")
    return {"rows": out, "changed": changed}


def _media(folder: ReportFolder, media: Mapping[str, Any] | None, root: str) -> dict[str, Any]:
    """Copy a run's video and stills into the report; their paths as the page sees them."""
    if not media:
        return {}
    out: dict[str, Any] = {}
    if media.get("video"):
        src = Path(media["video"])
        out["video"] = root + folder.copy(src, f"media/{safe_name(src.name)}")
    stills = []
    for t, png in media.get("stills", []):
        stills.append({"t": f"{t:.4g}", "src": root + folder.copy(png, f"media/{safe_name(Path(png).name)}")})
    out["stills"] = stills
    return out
