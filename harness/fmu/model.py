"""The FMUs' variables, one Python table per model, and what is generated from it.

The table is the one source of the variables' names and value references: the model
descriptions (`model_description`), the C side's `ValueReference` enum (`variables_header`,
`variables.h`) and, for the controller, the C code that reads, writes and defaults its
parameters (`parameters_header`, `parameters.h`) are all generated from it at build time,
written into the FMU's sources/ by `harness.fmu.build.stage_sources`. A controller parameter
is the field of the same name of the C core's TflParams (`fmu/src/tfl_core.h`); the staging
refuses a table and a header that do not match field for field (`struct_parameters`).
Array variables (the waypoints) are FMI 3.0 arrays with a `<Dimension>`; for FMI 2.0 they
become structured scalars `wp_x[1]` .. `wp_x[64]` (1-based) with consecutive value references.
The Kobuki plant FMU's table (`_kobuki`) is a binary FMU's: its model.c holds its parameters'
defaults and checks, which tests/test_fmu_build.py and tests/test_kobuki_fmu.py hold to the table.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import SimpleNamespace
from xml.sax.saxutils import quoteattr

from harness._version import __version__
from harness.cases.levels import (
    DEFAULT_LATENCY,
    DEFAULT_SEED,
    MAX_LATENCY,
    MAX_WHEEL_LAG,
    MUJOCO_LEVELS,
    WHEEL_RADIUS,
    WHEEL_RADIUS_RANGE,
)
from harness.core.controller import CORNER_STRATEGIES
from harness.core.pursuit import PurePursuitParams, RppParams, make_params
from harness.fmu.core_structs import parse_structs, tfl_params
from harness.paths import data_path

#: The repository's FMU sources (a source checkout or an editable install).
FMU_SOURCE_DIR = data_path("fmu")


def c_define(header: Path, name: str) -> int:
    """The integer value of `#define NAME value` in a C header of the FMU sources."""
    match = re.search(rf"^#define\s+{name}\s+(\d+)\s*$", header.read_text(encoding="utf-8"), re.MULTILINE)
    if not match:
        raise ValueError(f"{header}: no #define {name} <integer>")
    return int(match.group(1))


#: Most waypoints the controller FMU holds: the C core's TFL_MAX_WAYPOINTS, read from its definition.
WP_MAX = c_define(FMU_SOURCE_DIR / "src" / "tfl_core.h", "TFL_MAX_WAYPOINTS")
#: The generic sources every model shares, then the model's own (its config.h and model.c).
COMMON_SOURCES = ("tfl_core.c", "instance.c")
COMMON_HEADERS = ("tfl_core.h", "model.h")
#: The header generated from the table into the FMU's sources/ (`variables_header`).
VARIABLES_HEADER = "variables.h"
#: The header of a model's struct parameters generated into its sources/ (`parameters_header`).
PARAMETERS_HEADER = "parameters.h"
#: The C type of a struct field each table type is held in.
_C_TYPE = {"Real": "double", "Integer": "int", "Boolean": "int"}


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str  # "Real", "Integer" or "Boolean" (FMI 2.0 names; Float64, Int32, Boolean in FMI 3.0)
    causality: str
    variability: str
    description: str
    start: float | int | bool | tuple | None = None
    initial: str | None = None
    unit: str | None = None
    size: int | None = None  # an array of `size` elements (FMI 3.0 Dimension)
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Model:
    identifier: str
    description: str
    variables: tuple[Variable, ...]
    step_size: float
    stop_time: float
    units: tuple[str, ...] = field(default=("m", "rad", "m/s", "rad/s", "s", "1/s", "1/s2"))
    #: Per output, the variables its initial value is computed from (None: every input and
    #: parameter). The outputs after a step depend on no input (no direct feedthrough).
    initial_dependencies: tuple[tuple[str, tuple[str, ...]], ...] | None = None
    #: (C struct of tfl_core.h, ModelData's member of that type): each field of the struct is the
    #: parameter of its name, its C code generated (`parameters_header`); None: no such struct.
    parameter_struct: tuple[str, str] | None = None
    #: The parameters the model's own C code (its model.c) handles: all the others are fields of
    #: `parameter_struct`.
    own_parameters: tuple[str, ...] = ()
    #: The FMU sources' folder (`src/` and one folder per model): the repository's.
    source_root: Path = FMU_SOURCE_DIR
    #: The C header of src/ that declares `parameter_struct`.
    core_header: str = "tfl_core.h"
    #: More files of src/ in this model's sources (its .c files compiled with the others).
    extra_sources: tuple[str, ...] = ()
    #: The shared sources of `src/` it is compiled from (.c) and includes (.h).
    common_sources: tuple[str, ...] = COMMON_SOURCES
    common_headers: tuple[str, ...] = COMMON_HEADERS
    #: Further files of the model's own folder beside config.h and model.c (.c compiled, .h included).
    own_sources: tuple[str, ...] = ()
    #: True: a source FMU any importer compiles (its sources listed in the model description);
    #: False: a binary FMU (its sources/ kept for reading, but they need a library the FMU does not carry).
    source_fmu: bool = True
    #: Files the FMU carries in resources/ (their names there: the files' own).
    resource_files: tuple[Path, ...] = ()

    def initial_knowns(self, output: str) -> list[Variable]:
        """The inputs and parameters the initial value of `output` depends on, in table order."""
        named = dict(self.initial_dependencies or ())
        if output in named:
            return [v for v in self.variables if v.name in named[output]]
        return [v for v in self.variables if v.causality in ("input", "parameter")]

    @property
    def directory(self) -> Path:
        return self.source_root / self.identifier

    @property
    def token(self) -> str:
        """The GUID / instantiation token, read from the model's config.h (the C side owns it)."""
        text = (self.directory / "config.h").read_text()
        match = re.search(r'#define\s+INSTANTIATION_TOKEN\s+"([^"]+)"', text)
        if not match:
            raise ValueError(f"{self.directory / 'config.h'}: no INSTANTIATION_TOKEN")
        return match.group(1)

    def sources(self, fmi_version: int) -> tuple[str, ...]:
        extra = tuple(n for n in self.extra_sources if n.endswith(".c"))
        own = tuple(n for n in self.own_sources if n.endswith(".c"))
        return self.common_sources + extra + (f"fmi{fmi_version}Functions.c", "model.c") + own

    def source_paths(self, fmi_version: int | None = None) -> list[tuple[Path, str]]:
        """(path in the repository, name in the FMU's flat sources/ folder) of the source files
        of FMI version `fmi_version` (None: of both)."""
        src = self.source_root / "src"
        wrappers = ("fmi2Functions.c", "fmi3Functions.c") if fmi_version is None else (f"fmi{fmi_version}Functions.c",)
        files = [(src / n, n) for n in self.common_sources + self.common_headers + self.extra_sources + wrappers]
        files += [(self.directory / n, n) for n in ("config.h", "model.c", *self.own_sources)]
        return files

    def scalar_variables(self) -> list[Variable]:
        """The FMI 2.0 view: arrays expanded to structured scalars name[1] .. name[n]."""
        out = []
        for v in self.variables:
            if v.size is None:
                out.append(v)
                continue
            for i in range(v.size):
                out.append(
                    Variable(
                        name=f"{v.name}[{i + 1}]",
                        vr=v.vr + i,
                        type=v.type,
                        causality=v.causality,
                        variability=v.variability,
                        description=f"{v.description} (element {i + 1} of {v.size})",
                        start=v.start[i],
                        initial=v.initial,
                        unit=v.unit,
                        min=v.min,
                        max=v.max,
                    )
                )
        return out

    def c_enum_names(self) -> dict[str, int]:
        """The names of the C enum (`vr_<name>`) and their values."""
        return {f"vr_{v.name}": v.vr for v in self.variables}

    def __post_init__(self):
        # Every FMI 2.0 scalar (an array's elements included) needs a value reference of its own.
        taken: dict[int, str] = {}
        for v in self.scalar_variables():
            if v.vr in taken:
                raise ValueError(f"{self.identifier}: {v.name} and {taken[v.vr]} share value reference {v.vr}")
            taken[v.vr] = v.name


def variables_header(model: Model) -> str:
    """`variables.h` of `model`: its value references as the C enum `ValueReference` (`vr_<name>`),
    generated from the table; an array's name is its first element's value reference."""
    width = max(len(name) for name in model.c_enum_names()) + len(" = 000,")
    entries = []
    for i, v in enumerate(model.variables):
        entry = f"vr_{v.name} = {v.vr}" + ("," if i < len(model.variables) - 1 else "")
        what = f"{v.type} {v.causality}"
        if v.size:
            what += f", {v.size} elements: FMI 2.0 {v.name}[i] is vr_{v.name} + i - 1"
        entries.append(f"    {entry:<{width}} /* {what} */")
    return "\n".join(
        [
            f"/* {model.identifier}'s value references. Generated from the variable table of harness/fmu/model.py",
            " * by harness/fmu/build.py into the FMU's sources/: do not edit (edit the table). */",
            "#ifndef VARIABLES_H",
            "#define VARIABLES_H",
            "",
            "typedef enum {",
            *entries,
            "} ValueReference;",
            "",
            "#endif /* VARIABLES_H */",
            "",
        ]
    )


def struct_parameters(model: Model) -> list[tuple[Variable, str]]:
    """(table variable, C type) of each field of the model's `parameter_struct`, in the struct's
    order, read from the model's core header (tfl_core.h) of its sources; ValueError naming what does not match:
    a field without a scalar parameter of its name and type in the table, or a table parameter
    that is neither such a field nor one of the model's own."""
    if model.parameter_struct is None:
        return []
    struct, _ = model.parameter_struct
    header = model.source_root / "src" / model.core_header
    fields = parse_structs(header.read_text(encoding="utf-8")).get(struct)
    if fields is None:
        raise ValueError(f"{header}: no struct {struct} (the parameters of {model.identifier})")
    table = {v.name: v for v in model.variables if v.causality == "parameter"}
    out = []
    for name, ctype in fields:
        v = table.get(name)
        if v is None:
            raise ValueError(f"{struct}.{name}: no parameter {name} in {model.identifier}'s variable table")
        if v.size is not None or _C_TYPE.get(v.type) != ctype:
            table_type = f"{v.type}[{v.size}]" if v.size else v.type
            raise ValueError(f"{struct}.{name}: C type {ctype}, but the table's {name} is {table_type}")
        out.append((v, ctype))
    held = {name for name, _ in fields}
    for name in table:
        if name not in held and name not in model.own_parameters:
            raise ValueError(f"{model.identifier}'s parameter {name}: no field of {struct} and not one of the model's own")
    return out


@functools.cache
def _struct_names(model: Model) -> frozenset[str]:
    return frozenset(v.name for v, _ in struct_parameters(model))


def _c_literal(v: Variable) -> str:
    return repr(float(v.start)) if v.type == "Real" else str(int(v.start))  # a Boolean: 0 or 1


def parameters_header(model: Model) -> str:
    """`parameters.h` of `model`: for each field of its `parameter_struct` (`struct_parameters`),
    its default (the table's start), its getter and setter by value reference (an Integer with
    the table's min and max), its value by name and a line of all of them, as static inline C
    functions over the struct, generated from the table and the header."""
    fields = struct_parameters(model)
    struct, member = model.parameter_struct or ("", "")
    reals = [v for v, ctype in fields if ctype == "double"]
    ints = [v for v, ctype in fields if ctype == "int" and v.type == "Integer"]
    flags = [v for v, _ in fields if v.type == "Boolean"]

    def bound(value, default: str) -> str:
        return default if value is None else str(int(value))

    lines = [
        f"/* {model.identifier}'s parameters that are fields of {struct} (ModelData's `{member}`): their",
        " * defaults, their getters and setters by value reference, their values by name. Generated from",
        f" * the variable table of harness/fmu/model.py and {model.core_header} by harness/fmu/build.py into the FMU's",
        " * sources/: do not edit (edit the table and the header). */",
        "#ifndef PARAMETERS_H",
        "#define PARAMETERS_H",
        "",
        "#include <limits.h>",
        "#include <stdio.h>",
        "#include <string.h>",
        f'#include "{model.core_header}"',
        '#include "variables.h"',
        "",
        "/* The table's start values. */",
        f"static inline void params_defaults({struct} *p) {{",
        *[f"    p->{v.name} = {_c_literal(v)};" for v, _ in fields],
        "}",
        "",
        "/* The double field of value reference vr, its name in *name; NULL when vr is none. */",
        f"static inline double *params_float64({struct} *p, unsigned vr, const char **name) {{",
        "    switch (vr) {",
        *[f'    case vr_{v.name}: *name = "{v.name}"; return &p->{v.name};' for v in reals],
        "    default: return NULL;",
        "    }",
        "}",
        "",
        "/* The int field of value reference vr, its name and the table's min and max; NULL when vr is none. */",
        f"static inline int *params_int32({struct} *p, unsigned vr, const char **name, int *min, int *max) {{",
        "    switch (vr) {",
        *[
            f'    case vr_{v.name}: *name = "{v.name}"; *min = {bound(v.min, "INT_MIN")}; *max = {bound(v.max, "INT_MAX")}; '
            f"return &p->{v.name};"
            for v in ints
        ],
        "    default: (void)p; (void)name; (void)min; (void)max; return NULL;",
        "    }",
        "}",
        "",
        "/* The int field of the Boolean of value reference vr, its name in *name; NULL when vr is none. */",
        f"static inline int *params_boolean({struct} *p, unsigned vr, const char **name) {{",
        "    switch (vr) {",
        *[f'    case vr_{v.name}: *name = "{v.name}"; return &p->{v.name};' for v in flags],
        "    default: (void)p; (void)name; return NULL;",
        "    }",
        "}",
        "",
        "/* 1 and the value of the field called name[0 .. length) in *value; 0 when no field is called so. */",
        f"static inline int params_value(const {struct} *p, const char *name, size_t length, double *value) {{",
        *[
            f'    if (length == {len(v.name)} && strncmp(name, "{v.name}", length) == 0) {{ *value = p->{v.name}; return 1; }}'
            for v, _ in fields
        ],
        "    (void)p; (void)name; (void)length; (void)value;",
        "    return 0;",
        "}",
        "",
        "/* Every field as `name = value`, comma-separated, into text[size]. */",
        f"static inline void params_describe(const {struct} *p, char *text, size_t size) {{",
        '    snprintf(text, size, "'
        + ", ".join(f"{v.name} = {'%g' if c == 'double' else '%d'}" for v, c in fields)
        + '"'
        + "".join(f", p->{v.name}" for v, _ in fields)
        + ");",
        "}",
        "",
        "#endif /* PARAMETERS_H */",
        "",
    ]
    return "\n".join(lines)


def generated_sources(model: Model) -> dict[str, str]:
    """The files generated from the table into the FMU's sources/, by name."""
    out = {VARIABLES_HEADER: variables_header(model)}
    if model.parameter_struct is not None:
        out[PARAMETERS_HEADER] = parameters_header(model)
    return out


def _controller() -> Model:
    wp_x = (0.0, 10.0) + (0.0,) * (WP_MAX - 2)
    wp_y = (0.0,) * WP_MAX
    P = dict(causality="parameter", variability="fixed", initial="exact")
    return Model(
        identifier="TFLController",
        parameter_struct=("TflParams", "params"),
        own_parameters=("n_waypoints", "wp_x", "wp_y"),
        description=(
            "TFL path-following controller (Cardoso et al. 2021, law (20)) with its switching supervisor. "
            "A sampled controller: each doStep reads the pose inputs and sets the command outputs, held "
            "until the next step (no direct feedthrough)."
        ),
        step_size=0.01,
        stop_time=10.0,
        variables=(
            Variable("time", 0, "Real", "independent", "continuous", "simulation time", unit="s"),
            Variable("x", 1, "Real", "input", "continuous", "measured position x of the robot", 0.0, unit="m"),
            Variable("y", 2, "Real", "input", "continuous", "measured position y of the robot", 0.0, unit="m"),
            Variable("theta", 3, "Real", "input", "continuous", "measured heading of the robot", 0.0, unit="rad"),
            Variable(
                "v",
                10,
                "Real",
                "output",
                "discrete",
                "commanded linear speed (0 once the goal is reached)",
                unit="m/s",
                initial="calculated",
            ),
            Variable(
                "omega",
                11,
                "Real",
                "output",
                "discrete",
                "commanded angular velocity, law (20)",
                unit="rad/s",
                initial="calculated",
            ),
            Variable(
                "cross_track_error",
                12,
                "Real",
                "output",
                "discrete",
                "xi1: signed distance to the active segment's line, positive on the left",
                unit="m",
                initial="calculated",
            ),
            Variable(
                "active_segment",
                13,
                "Integer",
                "output",
                "discrete",
                "active segment, 0-based (the controller contract): segment i runs from wp_x[i+1] to wp_x[i+2]",
                initial="calculated",
            ),
            Variable(
                "goal_reached",
                14,
                "Boolean",
                "output",
                "discrete",
                "true once the robot is within switch_radius of the last waypoint (latched)",
                initial="calculated",
            ),
            Variable("k1", 20, "Real", description="gain k1 of law (20), > 0", start=2.0, unit="1/s2", min=0.0, **P),
            Variable("k2", 21, "Real", description="gain k2 of law (20), > 0", start=2.84, unit="1/s", min=0.0, **P),
            Variable("speed", 22, "Real", description="constant linear speed, > 0", start=1.0, unit="m/s", min=0.0, **P),
            Variable(
                "switch_radius",
                23,
                "Real",
                description="distance to a segment's end at which the next segment becomes active, > 0",
                start=0.5,
                unit="m",
                min=0.0,
                **P,
            ),
            Variable(
                "omega_max",
                24,
                "Real",
                description="saturation of |omega|; 0 disables the saturation (unsaturated law)",
                start=math.pi,
                unit="rad/s",
                min=0.0,
                **P,
            ),
            Variable(
                "n_waypoints", 25, "Integer", description="number of waypoints used, 2 to 64", start=2, min=2, max=WP_MAX, **P
            ),
            Variable(
                "corner",
                26,
                "Integer",
                description="corner strategy: " + ", ".join(f"{i} {name}" for i, name in enumerate(CORNER_STRATEGIES)),
                start=0,
                min=0,
                max=len(CORNER_STRATEGIES) - 1,
                **P,
            ),
            Variable(
                "rotate_above_deg",
                27,
                "Real",
                description="a turn starts above this heading error (at activation, or in U-), in (0, 180)",
                start=45.0,
                unit="deg",
                min=0.0,
                max=180.0,
                **P,
            ),
            Variable(
                "rotate_speed", 28, "Real", description="the turn's angular speed, > 0", start=1.8, unit="rad/s", min=0.0, **P
            ),
            Variable(
                "rotate_accel",
                29,
                "Real",
                description="the turn's angular acceleration and deceleration, > 0",
                start=3.2,
                unit="rad/s2",
                min=0.0,
                **P,
            ),
            Variable(
                "rotate_until_deg",
                30,
                "Real",
                description="the turn ends below this heading error, in (0, 90) and at most rotate_above_deg",
                start=22.5,
                unit="deg",
                min=0.0,
                max=90.0,
                **P,
            ),
            Variable(
                "wp_x",
                100,
                "Real",
                description="waypoint x coordinates; the first n_waypoints are used",
                start=wp_x,
                unit="m",
                size=WP_MAX,
                **P,
            ),
            Variable(
                "wp_y",
                200,
                "Real",
                description="waypoint y coordinates; the first n_waypoints are used",
                start=wp_y,
                unit="m",
                size=WP_MAX,
                **P,
            ),
        ),
    )


def _unicycle() -> Model:
    P = dict(causality="parameter", variability="fixed", initial="exact")
    return Model(
        identifier="Unicycle",
        initial_dependencies=(("x", ("x0",)), ("y", ("y0",)), ("theta", ("theta0",))),
        description=(
            "Kinematic unicycle, eq. (1) of Cardoso et al. (2021), integrated exactly over each "
            "communication step with (v, omega) held."
        ),
        step_size=0.01,
        stop_time=10.0,
        variables=(
            Variable("time", 0, "Real", "independent", "continuous", "simulation time", unit="s"),
            Variable("v", 1, "Real", "input", "continuous", "linear speed command", 0.0, unit="m/s"),
            Variable("omega", 2, "Real", "input", "continuous", "angular velocity command", 0.0, unit="rad/s"),
            Variable("x", 10, "Real", "output", "continuous", "position x", unit="m", initial="calculated"),
            Variable("y", 11, "Real", "output", "continuous", "position y", unit="m", initial="calculated"),
            Variable("theta", 12, "Real", "output", "continuous", "heading", unit="rad", initial="calculated"),
            Variable("x0", 20, "Real", description="initial position x", start=0.0, unit="m", **P),
            Variable("y0", 21, "Real", description="initial position y", start=0.0, unit="m", **P),
            Variable("theta0", 22, "Real", description="initial heading", start=0.0, unit="rad", **P),
        ),
    )


# ---------------------------------------------------------------- the Kobuki plant FMU

#: The Kobuki FMU's `fidelity` parameter: its values, in order (0, 1, 2).
KOBUKI_FIDELITIES = MUJOCO_LEVELS
#: The Kobuki FMU's `smoother` parameter: its values, in order. `kobuki_core` and `turtlebot` are the
#: presets of harness.plants.kobuki_model.SMOOTHERS; the `*_numbers` ones take the smoother_* parameters.
KOBUKI_SMOOTHERS = ("none", "kobuki_core", "turtlebot", "kobuki_core_numbers", "turtlebot_numbers")
#: mujoco-field's gyro by default, rad/s (harness.plants.mujoco's GYRO_BIAS, GYRO_NOISE; a test keeps them equal).
KOBUKI_GYRO_BIAS = 0.0003
KOBUKI_GYRO_NOISE = 0.0026
#: The bounds harness.plants.mujoco checks a case's `plant:` keys against (its MAX_*; a test keeps them equal).
KOBUKI_MAX_GYRO_SIGMA = 1.0
KOBUKI_MAX_GYRO_SCALE_ERROR = 10.0
KOBUKI_MAX_SMOOTHER_LIMIT = 1000.0
KOBUKI_MAX_SMOOTHER_SPEED = 100.0


def _kobuki() -> Model:
    P = dict(causality="parameter", variability="fixed", initial="exact")
    field_only = " (mujoco-field only; the other levels ignore it)"
    levels = ", ".join(f"{i} {name}" for i, name in enumerate(KOBUKI_FIDELITIES))
    smoothers = ", ".join(f"{i} {name}" for i, name in enumerate(KOBUKI_SMOOTHERS))
    low, high = WHEEL_RADIUS_RANGE

    def out(name: str, vr: int, unit: str, text: str) -> Variable:
        return Variable(name, vr, "Real", "output", "continuous", text, unit=unit, initial="calculated")

    def limit(name: str, vr: int, unit: str, text: str, top: float) -> Variable:
        return Variable(name, vr, "Real", description=text, start=0.0, unit=unit, min=0.0, max=top, **P)

    return Model(
        identifier="Kobuki",
        common_sources=("instance.c", "kobuki_field.c"),
        common_headers=("model.h", "kobuki_field.h"),
        own_sources=("kobuki_spec.c", "kobuki_spec.h"),
        source_fmu=False,
        resource_files=(data_path("mjcf") / "kobuki.xml",),
        initial_dependencies=(
            ("x", ("x0",)),
            ("y", ("y0",)),
            ("theta", ("theta0",)),
            ("x_true", ("x0",)),
            ("y_true", ("y0",)),
            ("theta_true", ("theta0",)),
            ("v_true", ()),
            ("omega_true", ()),
        ),
        description=(
            "The Kobuki (TurtleBot 2 base) simulated by MuJoCo at one of three fidelity levels: the MJCF "
            "model in resources/, 1 ms physics steps. Each doStep is one control period: the command (v, omega) "
            "read at its start passes the level's smoother, base saturation and latency to the wheel servos. "
            "Outputs x, y, theta are what a controller reads (wheel odometry and the gyro on mujoco-field, "
            "the true pose elsewhere); *_true are the true state."
        ),
        step_size=0.01,
        stop_time=10.0,
        variables=(
            Variable("time", 0, "Real", "independent", "continuous", "simulation time", unit="s"),
            Variable("v", 1, "Real", "input", "continuous", "commanded linear speed of the base", 0.0, unit="m/s"),
            Variable("omega", 2, "Real", "input", "continuous", "commanded angular velocity of the base", 0.0, unit="rad/s"),
            out("x", 10, "m", "position x the controller sees: wheel odometry on mujoco-field, the true one elsewhere"),
            out("y", 11, "m", "position y the controller sees: wheel odometry on mujoco-field, the true one elsewhere"),
            out("theta", 12, "rad", "heading the controller sees, unwrapped: the gyro's on mujoco-field, the true one elsewhere"),
            out("x_true", 13, "m", "true position x of the base"),
            out("y_true", 14, "m", "true position y of the base"),
            out("theta_true", 15, "rad", "true heading of the base, unwrapped (continuous)"),
            out("v_true", 16, "m/s", "true forward speed of the base"),
            out("omega_true", 17, "rad/s", "true yaw rate of the base"),
            Variable(
                "fidelity",
                20,
                "Integer",
                description=f"fidelity level: {levels}",
                start=1,
                min=0,
                max=len(KOBUKI_FIDELITIES) - 1,
                **P,
            ),
            Variable("x0", 21, "Real", description="initial position x", start=0.0, unit="m", **P),
            Variable("y0", 22, "Real", description="initial position y", start=0.0, unit="m", **P),
            Variable("theta0", 23, "Real", description="initial heading", start=0.0, unit="rad", **P),
            Variable(
                "latency",
                30,
                "Real",
                description="dead time from a command to the wheels, a whole number of 1 ms physics steps" + field_only,
                start=DEFAULT_LATENCY,
                unit="s",
                min=0.0,
                max=MAX_LATENCY,
                **P,
            ),
            Variable(
                "wheel_lag",
                31,
                "Real",
                description="time constant of a first-order lag of the wheel servos' set speed; 0: none",
                start=0.0,
                unit="s",
                min=0.0,
                max=MAX_WHEEL_LAG,
                **P,
            ),
            Variable(
                "wheel_radius_left",
                32,
                "Real",
                description="rolling radius of the left wheel in the physics; the base and odometry compute with 0.035 m",
                start=WHEEL_RADIUS,
                unit="m",
                min=low,
                max=high,
                **P,
            ),
            Variable(
                "wheel_radius_right",
                33,
                "Real",
                description="rolling radius of the right wheel in the physics; the base and odometry compute with 0.035 m",
                start=WHEEL_RADIUS,
                unit="m",
                min=low,
                max=high,
                **P,
            ),
            Variable(
                "gyro_scale_error",
                34,
                "Real",
                description="the gyro's published rate-dependent scale error times this; 0: an exact gyro" + field_only,
                start=1.0,
                min=-KOBUKI_MAX_GYRO_SCALE_ERROR,
                max=KOBUKI_MAX_GYRO_SCALE_ERROR,
                **P,
            ),
            Variable(
                "gyro_bias",
                35,
                "Real",
                description="standard deviation of the gyro's bias, drawn once per run" + field_only,
                start=KOBUKI_GYRO_BIAS,
                unit="rad/s",
                min=0.0,
                max=KOBUKI_MAX_GYRO_SIGMA,
                **P,
            ),
            Variable(
                "gyro_noise",
                36,
                "Real",
                description="standard deviation of the gyro's rate noise per control period" + field_only,
                start=KOBUKI_GYRO_NOISE,
                unit="rad/s",
                min=0.0,
                max=KOBUKI_MAX_GYRO_SIGMA,
                **P,
            ),
            Variable(
                "seed",
                37,
                "Integer",
                description="seed of the gyro's bias and noise (numpy's default_rng)" + field_only,
                start=DEFAULT_SEED,
                min=0,
                max=2**31 - 1,
                **P,
            ),
            Variable(
                "friction",
                38,
                "Real",
                description="wheel-floor sliding friction coefficient; 0: the level's own (10 on mujoco-ideal, 1 elsewhere)",
                start=0.0,
                min=0.0,
                **P,
            ),
            Variable("payload", 39, "Real", description="mass on the top plate; 0: none", start=0.0, unit="kg", min=0.0, **P),
            Variable(
                "smoother",
                40,
                "Integer",
                description=f"acceleration limiter on (v, omega), once per doStep: {smoothers}",
                start=0,
                min=0,
                max=len(KOBUKI_SMOOTHERS) - 1,
                **P,
            ),
            limit(
                "smoother_accel",
                41,
                "m/s2",
                "the smoother's linear acceleration limit (*_numbers), > 0",
                KOBUKI_MAX_SMOOTHER_LIMIT,
            ),
            limit(
                "smoother_decel",
                42,
                "m/s2",
                "the smoother's linear deceleration limit (*_numbers), > 0",
                KOBUKI_MAX_SMOOTHER_LIMIT,
            ),
            limit(
                "smoother_angular_accel",
                43,
                "rad/s2",
                "the smoother's angular acceleration limit (*_numbers), > 0",
                KOBUKI_MAX_SMOOTHER_LIMIT,
            ),
            limit(
                "smoother_angular_decel",
                44,
                "rad/s2",
                "the smoother's angular deceleration limit (*_numbers), > 0",
                KOBUKI_MAX_SMOOTHER_LIMIT,
            ),
            limit(
                "smoother_speed_limit",
                45,
                "m/s",
                "turtlebot_numbers: |v| clipped to this first; 0: no clipping",
                KOBUKI_MAX_SMOOTHER_SPEED,
            ),
            limit(
                "smoother_angular_speed_limit",
                46,
                "rad/s",
                "turtlebot_numbers: |omega| clipped to this first; 0: no clipping",
                KOBUKI_MAX_SMOOTHER_SPEED,
            ),
        ),
    )


MODELS: dict[str, Model] = {m.identifier: m for m in (_controller(), _unicycle(), _kobuki())}


# ---------------------------------------------------------------- the pursuit path followers (harness.core.pursuit)

#: The Python defaults of each pursuit model's own parameters, by FMU (their starts in the table).
PURSUIT_MODELS = {"PurePursuit": PurePursuitParams, "RegulatedPurePursuit": RppParams}
#: Each own parameter of the pursuit FMUs: (unit, description). Nav2's names and meanings.
_PURSUIT_DOC = {
    "lookahead_dist": ("m", "lookahead distance L: the goal point is this far from the robot, > 0"),
    "min_lookahead_dist": ("m", "velocity-scaled lookahead: its lower bound, > 0, at most max_lookahead_dist"),
    "max_lookahead_dist": ("m", "velocity-scaled lookahead: its upper bound, > 0"),
    "lookahead_time": ("s", "velocity-scaled lookahead: the previous command's |v| times this, > 0"),
    "use_velocity_scaled_lookahead_dist": (None, "scale the lookahead with the speed (else lookahead_dist)"),
    "use_regulated_linear_velocity_scaling": (None, "slow down on arcs of radius below regulated_linear_scaling_min_radius"),
    "regulated_linear_scaling_min_radius": ("m", "the radius below which the speed is scaled by radius / this, > 0"),
    "regulated_linear_scaling_min_speed": ("m/s", "the regulated speed's lower bound, >= 0 (the speed stays at most speed)"),
    "min_approach_linear_velocity": ("m/s", "the approach speed's lower bound near the path's end, > 0"),
    "approach_velocity_scaling_dist": ("m", "path length left at which the approach slow-down starts, > 0"),
    "use_rotate_to_heading": (None, "rotate in place while the goal point's angle exceeds rotate_to_heading_min_angle"),
    "rotate_to_heading_min_angle": ("rad", "the angle to the goal point above which it rotates in place, in (0, pi)"),
    "rotate_to_heading_angular_vel": ("rad/s", "the angular velocity of the rotation in place, > 0"),
    "max_angular_accel": ("rad/s2", "the rotation's angular acceleration limit, > 0"),
}


def _pursuit(identifier: str, token_note: str) -> Model:
    """A pursuit path follower's FMU: the contract's variables (inputs x, y, theta; outputs v,
    omega, active_segment from 0, reason; parameters n_waypoints, wp_x, wp_y, speed,
    switch_radius) and the fields of its parameter struct (fmu/src/pursuit_core.h)."""
    defaults = PURSUIT_MODELS[identifier](speed=0.5, switch_radius=0.25)  # Nav2's max_linear_vel, xy_goal_tolerance
    wp_x = (0.0, 10.0) + (0.0,) * (WP_MAX - 2)
    wp_y = (0.0,) * WP_MAX
    P = dict(causality="parameter", variability="fixed", initial="exact")
    out = dict(causality="output", variability="discrete", initial="calculated")
    own = []
    for i, f in enumerate(fields(defaults)):
        value = getattr(defaults, f.name)
        if f.name == "speed":
            own.append(
                Variable(
                    "speed", 20 + i, "Real", description="the nominal linear speed, > 0", start=value, unit="m/s", min=0.0, **P
                )
            )
        elif f.name == "switch_radius":
            own.append(
                Variable(
                    "switch_radius",
                    20 + i,
                    "Real",
                    description="the goal is reached within this distance of the last waypoint, > 0",
                    start=value,
                    unit="m",
                    min=0.0,
                    **P,
                )
            )
        elif isinstance(value, bool):
            own.append(Variable(f.name, 20 + i, "Boolean", description=_PURSUIT_DOC[f.name][1], start=value, **P))
        else:
            unit, text = _PURSUIT_DOC[f.name]
            own.append(Variable(f.name, 20 + i, "Real", description=text, start=value, unit=unit, min=0.0, **P))
    return Model(
        identifier=identifier,
        parameter_struct=("PpParams" if identifier == "PurePursuit" else "RppParams", "params"),
        own_parameters=("n_waypoints", "wp_x", "wp_y"),
        core_header="pursuit_core.h",
        extra_sources=("pursuit_core.c", "pursuit_core.h", "pursuit_fmu.c", "pursuit_fmu.h"),
        description=(
            f"{token_note} A sampled path follower of the tfl-harness controller contract: each doStep reads "
            "the pose inputs and sets the command outputs, held until the next step (no direct feedthrough)."
        ),
        step_size=0.01,
        stop_time=10.0,
        variables=(
            Variable("time", 0, "Real", "independent", "continuous", "simulation time", unit="s"),
            Variable("x", 1, "Real", "input", "continuous", "measured position x of the robot", 0.0, unit="m"),
            Variable("y", 2, "Real", "input", "continuous", "measured position y of the robot", 0.0, unit="m"),
            Variable("theta", 3, "Real", "input", "continuous", "measured heading of the robot", 0.0, unit="rad"),
            Variable("v", 10, "Real", description="commanded linear speed (0 once the goal is reached)", unit="m/s", **out),
            Variable("omega", 11, "Real", description="commanded angular velocity", unit="rad/s", **out),
            Variable(
                "active_segment",
                12,
                "Integer",
                description="the segment of the closest point of the path, from 0: segment i runs from waypoint i to i+1",
                **out,
            ),
            Variable("reason", 13, "Integer", description="0 following, 1 at the goal (stopped), 2 rotating in place", **out),
            *own,
            Variable(
                "n_waypoints", 50, "Integer", description="number of waypoints used, 2 to 64", start=2, min=2, max=WP_MAX, **P
            ),
            *(
                Variable(
                    name,
                    vr,
                    "Real",
                    description=f"waypoint {axis} coordinates; the first n_waypoints are used",
                    start=start,
                    unit="m",
                    size=WP_MAX,
                    **P,
                )
                for name, vr, axis, start in (("wp_x", 100, "x", wp_x), ("wp_y", 200, "y", wp_y))
            ),
        ),
    )


def _pursuit_models() -> tuple[Model, ...]:
    return (
        _pursuit("PurePursuit", "Pure pursuit (Coulter 1992): curvature 2 sin(alpha) / L toward the goal point at distance L."),
        _pursuit(
            "RegulatedPurePursuit",
            "Nav2's Regulated Pure Pursuit with rotate-to-heading (nav2_regulated_pure_pursuit_controller), without a costmap.",
        ),
    )


MODELS.update({m.identifier: m for m in _pursuit_models()})


def follower_parameters(
    identifier: str, waypoints, speed: float, switch_radius: float, own: dict | None = None, fmi_version: int = 2
) -> dict[str, float | int | bool | list[float]]:
    """A pursuit FMU's parameters for a path and the controller's own `params` (checked as the
    Python twin checks them: ValueError naming a bad one): speed, switch_radius and each own
    parameter (a Boolean a bool), n_waypoints, and the waypoints as `controller_parameters` gives them."""
    held = make_params(PURSUIT_MODELS[identifier], SimpleNamespace(speed=speed, switch_radius=switch_radius), own)
    if len(waypoints) > WP_MAX:
        raise ValueError(f"{len(waypoints)} waypoints, but the {identifier} FMU holds at most {WP_MAX}")
    params: dict[str, float | int | bool | list[float]] = {f.name: getattr(held, f.name) for f in fields(held)}
    params["n_waypoints"] = len(waypoints)
    if fmi_version == 2:
        for i, (x, y) in enumerate(waypoints, start=1):
            params[f"wp_x[{i}]"] = float(x)
            params[f"wp_y[{i}]"] = float(y)
    else:
        pad = [0.0] * (WP_MAX - len(waypoints))
        params["wp_x"] = [float(p[0]) for p in waypoints] + pad
        params["wp_y"] = [float(p[1]) for p in waypoints] + pad
    return params


def controller_parameters(case, fmi_version: int = 2) -> dict[str, float | int | list[float]]:
    """The controller FMU's parameters for `case` (a cases.Case): the one mapping from a case to
    FMU variables, for the back-ends, the SSP and the Cross-Check files.

    Each field of TflParams as `core_structs.tfl_params` holds it (omega_max 0: unsaturated,
    corner the index in CORNER_STRATEGIES), a float or an int as the table types it, in the
    table's order; n_waypoints; and the waypoints: FMI 2.0 scalars `wp_x[1]`.. `wp_y[n]`, FMI 3.0 arrays `wp_x`, `wp_y` of
    WP_MAX values, zero-padded.
    """
    model = MODELS["TFLController"]
    held = tfl_params(case.controller)
    fields = _struct_names(model)
    params: dict[str, float | int | list[float]] = {}
    for v in model.variables:  # in the table's order: each TflParams field as the table types it
        if v.name in fields:
            params[v.name] = float(getattr(held, v.name)) if v.type == "Real" else int(getattr(held, v.name))
        elif v.name == "n_waypoints":
            params[v.name] = len(case.path)
    if len(case.path) > WP_MAX:
        raise ValueError(f"{len(case.path)} waypoints, but the controller FMU holds at most {WP_MAX}")
    if fmi_version == 2:
        for i, (x, y) in enumerate(case.path, start=1):
            params[f"wp_x[{i}]"] = float(x)
            params[f"wp_y[{i}]"] = float(y)
    else:
        pad = [0.0] * (WP_MAX - len(case.path))
        params["wp_x"] = [float(p[0]) for p in case.path] + pad
        params["wp_y"] = [float(p[1]) for p in case.path] + pad
    return params


def get_model(identifier: str) -> Model:
    try:
        return MODELS[identifier]
    except KeyError:
        raise ValueError(f"unknown FMU model {identifier!r}; expected one of {', '.join(MODELS)}") from None


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def _units_xml(model: Model, indent: str) -> list[str]:
    used = sorted({v.unit for v in model.variables if v.unit})
    base = {
        "m": 'm="1"',
        "rad": 'rad="1"',
        "m/s": 'm="1" s="-1"',
        "rad/s": 'rad="1" s="-1"',
        "s": 's="1"',
        "1/s": 's="-1"',
        "1/s2": 's="-2"',
        "rad/s2": 'rad="1" s="-2"',
        "deg": 'rad="1" factor="0.017453292519943295"',
        "kg": 'kg="1"',
        "m/s2": 'm="1" s="-2"',
    }
    lines = [f"{indent}<UnitDefinitions>"]
    for u in used:
        lines.append(f"{indent}  <Unit name={quoteattr(u)}><BaseUnit {base[u]}/></Unit>")
    lines.append(f"{indent}</UnitDefinitions>")
    return lines


def model_description_2(model: Model) -> str:
    """modelDescription.xml for FMI 2.0 co-simulation."""
    scalars = model.scalar_variables()
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(model.identifier)} guid={quoteattr(model.token)}',
        f"  description={quoteattr(model.description)}",
        f'  generationTool="tfl-harness {__version__}" version="{__version__}" variableNamingConvention="structured"',
        '  numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{model.identifier}" canHandleVariableCommunicationStepSize="true"',
        '    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"'
        + (">" if model.source_fmu else "/>"),
        *(
            ["    <SourceFiles>", *[f'      <File name="{s}"/>' for s in model.sources(2)], "    </SourceFiles>"]
            if model.source_fmu
            else []
        ),
        *(["  </CoSimulation>"] if model.source_fmu else []),
        *_units_xml(model, "  "),
        f'  <DefaultExperiment startTime="0" stopTime="{_fmt(model.stop_time)}" stepSize="{_fmt(model.step_size)}"/>',
        "  <ModelVariables>",
    ]
    index_of = {}
    for i, v in enumerate(scalars, start=1):
        index_of[v.name] = i
        attrs = [
            f"name={quoteattr(v.name)}",
            f'valueReference="{v.vr}"',
            f'causality="{v.causality}"',
            f'variability="{v.variability}"',
        ]
        if v.initial and v.causality not in ("input", "independent"):
            attrs.append(f'initial="{v.initial}"')
        attrs.append(f"description={quoteattr(v.description)}")
        type_attrs = []
        if v.type == "Real" and v.unit:
            type_attrs.append(f'unit="{v.unit}"')
        if v.min is not None:
            type_attrs.append(f'min="{_fmt(v.min)}"')
        if v.max is not None:
            type_attrs.append(f'max="{_fmt(v.max)}"')
        if v.start is not None:
            type_attrs.append(f'start="{_fmt(v.start)}"')
        lines.append(f"    <ScalarVariable {' '.join(attrs)}> <!-- index {i} -->")
        lines.append(f"      <{v.type}{'' if not type_attrs else ' ' + ' '.join(type_attrs)}/>")
        lines.append("    </ScalarVariable>")
    lines.append("  </ModelVariables>")
    outputs = [v for v in scalars if v.causality == "output"]
    lines += ["  <ModelStructure>", "    <Outputs>"]
    for v in outputs:
        # sampled controller: no direct feedthrough; the plant's outputs are its states
        lines.append(f'      <Unknown index="{index_of[v.name]}" dependencies=""/>')
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    for v in outputs:
        # In initialization mode the outputs follow the inputs and parameters (see model.c).
        knowns = [
            index_of[k.name] if k.size is None else index_of[f"{k.name}[{i + 1}]"]
            for k in model.initial_knowns(v.name)
            for i in range(k.size or 1)
        ]
        lines.append(f'      <Unknown index="{index_of[v.name]}" dependencies="{" ".join(map(str, sorted(knowns)))}"/>')
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


_FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def model_description_3(model: Model) -> str:
    """modelDescription.xml for FMI 3.0 co-simulation."""
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(model.identifier)} '
        f"instantiationToken={quoteattr(model.token)}",
        f"  description={quoteattr(model.description)}",
        f'  generationTool="tfl-harness {__version__}" version="{__version__}" variableNamingConvention="structured">',
        f'  <CoSimulation modelIdentifier="{model.identifier}" canHandleVariableCommunicationStepSize="true"',
        '    canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" providesIntermediateUpdate="false"/>',
        *_units_xml(model, "  "),
        f'  <DefaultExperiment startTime="0" stopTime="{_fmt(model.stop_time)}" stepSize="{_fmt(model.step_size)}"/>',
        "  <ModelVariables>",
    ]
    for v in model.variables:
        t = _FMI3_TYPE[v.type]
        attrs = [
            f"name={quoteattr(v.name)}",
            f'valueReference="{v.vr}"',
            f'causality="{v.causality}"',
            f'variability="{v.variability}"',
        ]
        if v.initial and v.causality not in ("input", "independent"):
            attrs.append(f'initial="{v.initial}"')
        attrs.append(f"description={quoteattr(v.description)}")
        if t == "Float64" and v.unit:
            attrs.append(f'unit="{v.unit}"')
        if v.min is not None:
            attrs.append(f'min="{_fmt(v.min)}"')
        if v.max is not None:
            attrs.append(f'max="{_fmt(v.max)}"')
        if v.start is not None:
            start = " ".join(_fmt(s) for s in v.start) if v.size else _fmt(v.start)
            attrs.append(f'start="{start}"')
        if v.size:
            lines.append(f"    <{t} {' '.join(attrs)}>")
            lines.append(f'      <Dimension start="{v.size}"/>')
            lines.append(f"    </{t}>")
        else:
            lines.append(f"    <{t} {' '.join(attrs)}/>")
    lines.append("  </ModelVariables>")
    outputs = [v for v in model.variables if v.causality == "output"]
    lines.append("  <ModelStructure>")
    for v in outputs:
        lines.append(f'    <Output valueReference="{v.vr}" dependencies=""/>')
    for v in outputs:
        knowns = " ".join(str(k.vr) for k in model.initial_knowns(v.name))
        lines.append(f'    <InitialUnknown valueReference="{v.vr}" dependencies="{knowns}"/>')
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def build_description_3(model: Model) -> str:
    """sources/buildDescription.xml (FMI 3.0): what fmpy and other importers compile."""
    files = "\n".join(f'      <SourceFile name="{s}"/>' for s in model.sources(3))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<fmiBuildDescription fmiVersion="3.0">\n'
        f'  <BuildConfiguration modelIdentifier="{model.identifier}">\n'
        '    <SourceFileSet language="C99">\n'
        f"{files}\n"
        "    </SourceFileSet>\n"
        "  </BuildConfiguration>\n"
        "</fmiBuildDescription>\n"
    )


def model_description(model: Model, fmi_version: int, generated_at: str | None = None) -> str:
    """The model description of FMI version `fmi_version`; `generated_at` (ISO 8601, UTC): its
    `generationDateAndTime` (the build's time; None: left out, the text then depends on the
    sources alone)."""
    if fmi_version == 2:
        text = model_description_2(model)
    elif fmi_version == 3:
        text = model_description_3(model)
    else:
        raise ValueError(f"FMI version must be 2 or 3, got {fmi_version!r}")
    if generated_at is None:
        return text
    tool = f'generationTool="tfl-harness {__version__}"'
    return text.replace(tool, f'{tool} generationDateAndTime="{generated_at}"', 1)


def check_case_fits(case) -> None:
    """CaseError unless the controller FMU can hold `case` (a cases.Case): TFL's gains (a case naming
    a contract controller may leave them out), at most WP_MAX waypoints."""
    from harness.errors import CaseError

    if not getattr(case, "tfl_gains", True):
        raise CaseError(
            case.source, "controller.k1", f"TFL's FMU needs its gains k1 and k2; the case names {case.controller_name}"
        )
    if len(case.path) > WP_MAX:
        raise CaseError(case.source, "path", f"{len(case.path)} waypoints, but the controller FMU holds at most {WP_MAX}")
