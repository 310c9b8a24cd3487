"""The scenario space: a base case, an optional generated path, and parameter values -> a validated case.

A campaign (and a falsifier) explores scenarios that differ from one base case in a few
scalars. This module turns one point of that space into a case, through the normal case
loader, so a scenario is valid exactly when the same case written as a file would be.

Interface
---------
``make_scenario(base, params, *, path=None, base_dir=None, name=None, expect=None, fidelity=None,
source=None) -> Scenario``

- ``base``: a case file (``str`` / ``Path``; a relative one is taken relative to ``base_dir``,
  e.g. the campaign file's folder) or an inline case mapping (as the YAML would parse). The
  mapping is copied, never changed. For many scenarios read the file once with
  ``read_base(base, base_dir)`` and pass the mapping.
- ``path``: ``None`` (the base's own waypoints) or a path family, one key of ``PATH_FAMILIES``:
  ``{"corner": {"turn_deg", "leg_in", "leg_out"}}``: (0, 0) -> (leg_in, 0) -> leg_out further at
  turn_deg (positive: left); ``{"zigzag": {"n", "leg", "turn_deg"}}``: n legs of length ``leg``
  from (0, 0) along +x, turning by turn_deg left first, then alternately right and left.
  Every key of the family must be given (here or through ``params``): no silent default.
- ``params``: dotted name -> value. ``controller.speed``, ``initial_state.heading``,
  ``plant.seed``, ``duration``, ``expect.max_deviation``, any key of the case, including keys a
  later schema adds (``controller.corner``: a string is a value like any other); a list element by
  its index (``path.2.1``: y of waypoint 2); ``path.<family>.<key>`` sets a key of the path family
  (and selects that family when ``path`` is None). Values are plain YAML scalars (numpy scalars
  are converted).
- ``name``: the scenario's case name (default: the base's); ``expect``: the scenario's ``expect``
  mapping (default: the base's; a campaign passes ``{}``, it maps outcomes); ``fidelity``: its
  level list (default: the base's); ``source``: how errors name the scenario (default: the base
  file, else ``<scenario>``).

It never raises for a bad scenario: the result's ``error`` holds the loader's one-line message
(``"corner.yaml[17]: controller.speed: must be > 0, got -0.1"``) and ``case`` is None. A
``Scenario`` with ``ok`` has ``case``, a `harness.cases.loader.Case`, and ``data``, the case mapping
it was parsed from (JSON/YAML-ready: dump it to get a case file that reproduces the scenario).
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.cases.kinds import CASE, check_kind
from harness.cases.loader import Case, parse_case, read_yaml
from harness.cases.overrides import Override, relabel
from harness.cases.overrides import apply as apply_overrides
from harness.cases.overrides import set_dotted as _set_dotted
from harness.errors import CaseError

#: Generated path families and the keys each needs.
#: The largest magnitude of a number a scenario space names (a campaign axis's value, a search's
#: bound): every output holds it (CSV, Parquet's int64 and float64 columns, a map's cell edges and
#: ticks), and the differences of two such numbers (a step, a cell's width) are exact to about 0.1
#: (float64 has 53 bits).
MAX_MAGNITUDE = 1e15

#: The axis that names the run's controller (its values: controller names), not a key of the case.
CONTROLLER_AXIS = "controller"

PATH_FAMILIES = {
    "corner": ("turn_deg", "leg_in", "leg_out"),
    "zigzag": ("n", "leg", "turn_deg"),
}


@dataclass(frozen=True)
class Scenario:
    """One point of the scenario space: its parameters and the case they make, or why not."""

    params: Mapping[str, Any]
    data: Mapping[str, Any] | None
    case: Case | None
    error: str | None

    @property
    def ok(self) -> bool:
        return self.error is None


def family_key_problem(name: str) -> str | None:
    """What is wrong with dotted parameter `name` as a key of a path family (None: nothing)."""
    head, _, rest = name.partition(".")
    family, _, key = rest.partition(".")
    if head == "path" and family in PATH_FAMILIES and key not in PATH_FAMILIES[family]:
        return f"unknown key of path family {family}; expected one of: {', '.join(PATH_FAMILIES[family])}"
    return None


def read_base(
    base: str | Path | Mapping[str, Any], base_dir: str | Path | None = None, referrer: str | None = None
) -> dict[str, Any]:
    """The base case as a mapping: the file read (relative to `base_dir`), or a copy of the mapping.

    CaseError when it cannot be read or is not a mapping: with `referrer` (the campaign or
    falsification file whose `base` names it) the line names that file and its field first,
    then what is wrong with the file it names (`spec.yaml: base: ../x.yaml: no such file`)."""
    if isinstance(base, Mapping):
        return copy.deepcopy(dict(base))
    if referrer is not None:
        if not isinstance(base, (str, Path)) or not str(base).strip():
            raise CaseError(referrer, "base", "is empty: name the base case file, relative to this file")
        if (Path(base_dir or ".") / base).is_dir():
            raise CaseError(referrer, "base", f"{str(base)!r} is a folder: name the base case file, relative to this file")
        try:
            return read_base(base, base_dir)
        except CaseError as exc:
            # the same error (a WrongKind stays one), its line led by the referring file and field
            exc.message, exc.source, exc.field = str(exc), referrer, "base"
            exc.args = (f"{referrer}: base: {exc.message}",)
            raise exc from None
    file = Path(base)
    if base_dir is not None and not file.is_absolute():
        file = Path(base_dir) / file
    data = read_yaml(file)
    check_kind(data, str(file), CASE)
    if not isinstance(data, dict):
        raise CaseError(str(file), None, f"must hold a mapping of keys, got {type(data).__name__}")
    ctrl = data.get("controller")
    if isinstance(ctrl, dict) and isinstance(ctrl.get("fmu"), str) and not Path(ctrl["fmu"]).is_absolute():
        ctrl["fmu"] = str(file.parent / ctrl["fmu"])  # relative to the base case's file, wherever the scenario's source is
    return data


def family_waypoints(family: str, values: Mapping[str, Any], where: str = "path") -> list[list[float]]:
    """The waypoints of path family `family` with `values`; ValueError naming the key when one is bad."""
    if family not in PATH_FAMILIES:
        raise ValueError(f"{where}: unknown path family {family!r}; expected one of: {', '.join(PATH_FAMILIES)}")
    keys = PATH_FAMILIES[family]
    for key in values:
        if key not in keys:
            raise ValueError(f"{where}.{family}.{key}: unknown key; expected one of: {', '.join(keys)}")
    for key in keys:
        if key not in values:
            raise ValueError(f"{where}.{family}.{key}: is required but missing")
        value = values[key]
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise ValueError(f"{where}.{family}.{key}: must be a finite number, got {value!r}")
    turn = math.radians(float(values["turn_deg"]))
    if family == "corner":
        leg_in, leg_out = float(values["leg_in"]), float(values["leg_out"])
        for key, value in (("leg_in", leg_in), ("leg_out", leg_out)):
            if value <= 0.0:
                raise ValueError(f"{where}.corner.{key}: must be > 0, got {value!r}")
        return [[0.0, 0.0], [leg_in, 0.0], [leg_in + leg_out * math.cos(turn), leg_out * math.sin(turn)]]
    n, leg = values["n"], float(values["leg"])
    if float(n) != int(n) or int(n) < 1:
        raise ValueError(f"{where}.zigzag.n: must be a whole number >= 1, got {n!r}")
    if leg <= 0.0:
        raise ValueError(f"{where}.zigzag.leg: must be > 0, got {leg!r}")
    points = [[0.0, 0.0]]
    heading = 0.0
    for i in range(int(n)):
        x, y = points[-1]
        points.append([x + leg * math.cos(heading), y + leg * math.sin(heading)])
        heading += turn if i % 2 == 0 else -turn  # left first, then alternating
    return points


def _plain(value: Any) -> Any:
    """A YAML-ready scalar: numpy scalars become Python ones (the schema checks Python types)."""
    if hasattr(value, "item") and callable(value.item) and not isinstance(value, (list, dict, str)):
        return value.item()
    return value


def overridden_base(base: Mapping[str, Any], overrides: Sequence[Override], source: str) -> dict[str, Any]:
    """`base` (a campaign's or a search's base case, parsed YAML) with the `--set` overrides, each
    checked as the case file would check it: CaseError naming the `--set` whose value the case
    format refuses (a base that is incomplete without its path family or axes is not refused here)."""
    if not overrides:
        return dict(base)
    data = apply_overrides(dict(base), overrides, source)
    try:
        parse_case(data, source)
    except CaseError as exc:
        named = relabel(exc, overrides)
        if named is not exc:
            raise named from None
    return data


def make_scenario(
    base: str | Path | Mapping[str, Any],
    params: Mapping[str, Any],
    *,
    path: Mapping[str, Mapping[str, Any]] | None = None,
    base_dir: str | Path | None = None,
    name: str | None = None,
    expect: Mapping[str, Any] | None = None,
    fidelity: list[str] | tuple[str, ...] | None = None,
    source: str | None = None,
) -> Scenario:
    """The case at point `params` of the space around `base` (see the module's docstring)."""
    params = {str(k): _plain(v) for k, v in params.items()}
    where = source or (str(base) if not isinstance(base, Mapping) else "<scenario>")
    try:
        data = read_base(base, base_dir)
    except CaseError as exc:
        return Scenario(params, None, None, str(exc))

    def fail(message: str) -> Scenario:
        return Scenario(params, data, None, f"{where}: {message}")

    family_values: dict[str, dict[str, Any]] = {}
    if path is not None:
        if not isinstance(path, Mapping) or len(path) != 1:
            return fail(f"path: a path family is one of {', '.join(PATH_FAMILIES)} with its keys, got {path!r}")
        ((family, values),) = path.items()
        if not isinstance(values, Mapping):
            return fail(f"path.{family}: must be a mapping of {', '.join(PATH_FAMILIES.get(family, ()))}")
        family_values[str(family)] = {str(k): _plain(v) for k, v in values.items()}
    ordinary = {}
    for key, value in params.items():
        head, _, rest = key.partition(".")
        family = rest.partition(".")[0]
        if key == CONTROLLER_AXIS:
            continue  # the run's controller, chosen by the campaign: not the case's data
        if head == "path" and family in PATH_FAMILIES:
            sub = rest.partition(".")[2]
            if not sub or "." in sub:
                return fail(f"{key}: a path-family parameter is path.{family}.<key>")
            if family_values and family not in family_values:
                return fail(f"{key}: the path family is {next(iter(family_values))}, not {family}")
            family_values.setdefault(family, {})[sub] = value
        else:
            ordinary[key] = value
    if len(family_values) > 1:
        return fail(f"path: one path family at a time, got {', '.join(family_values)}")
    try:
        if family_values:
            ((family, values),) = family_values.items()
            data["path"] = family_waypoints(family, values)
        if name is not None:
            data["name"] = name
        if expect is not None:
            data["expect"] = copy.deepcopy(dict(expect))
        if fidelity is not None:
            data["fidelity"] = list(fidelity)
        for key, value in ordinary.items():
            _set_dotted(data, key, value)
    except ValueError as exc:
        return fail(str(exc))
    try:
        case = parse_case(data, where)
    except CaseError as exc:
        return Scenario(params, data, None, str(exc))
    return Scenario(params, data, case, None)
