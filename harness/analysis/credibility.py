"""The credibility evidence of the harness's verdicts, per factor of ASME V&V 40 and of NASA-STD-7009A.

One table in code (`FACTORS`, `NASA_FACTORS`), from which `docs/generate.py` writes the
credibility page (`docs/credibility.md`): per factor, what the harness shows (the tests by
node id, the commands, the pages holding the tables) and what is missing. `tests/test_credibility.py`
checks that every test named exists and every page and section linked is there, so the page
cannot name evidence the tree no longer holds.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Factor:
    """A credibility factor and the harness's evidence for it."""

    #: The factor's name, as the standard has it.
    name: str
    #: What the factor asks, in a line.
    asks: str
    #: What the harness shows, sentence by sentence.
    evidence: tuple[str, ...]
    #: The tests that show it: pytest node ids (`tests/test_x.py::test_name`, without parameters).
    tests: tuple[str, ...] = ()
    #: The pages (and sections) holding its tables: docs-relative links (`page.md#anchor`).
    pages: tuple[str, ...] = ()
    #: What is not shown.
    missing: tuple[str, ...] = ()


#: ASME V&V 40-2018's credibility factors (verification, validation, applicability), in its order.
FACTORS = (
    Factor(
        "Code verification",
        "Is the software correct, and are the numerical algorithms implemented as specified?",
        (
            "TFL's law, its supervisor and condition (32) are checked against the paper's equations "
            "(the decay rate of a small offset, the heading-error form, the segment switching).",
            "The numpy STL monitor gives rtamt's robustness to the bit on every shipped requirement and on random "
            "formulas; the metrics are numpy's own reductions bit for bit.",
            "Every FMU is fuzzed (random call sequences and hostile values, corrupted states) and run under valgrind; "
            "fmpy's validation finds no problem in their model descriptions.",
            "Lint and the layer rules run with the tests.",
        ),
        (
            "tests/test_controller.py::test_omega_equals_the_law_in_heading_error_form",
            "tests/test_controller.py::test_small_offset_decays_as_s2_plus_k2_s_plus_v_k1",
            "tests/test_controller.py::test_supervisor_keeps_segment_until_switch_circle",
            "tests/test_stl.py::test_rtamt_agrees_with_the_metrics_over_the_library",
            "tests/test_stl.py::test_the_numpy_monitor_gives_rtamts_bits_on_random_formulas_and_traces",
            "tests/test_metrics.py::test_max_distance_to_polyline_is_the_largest_distance_bit_for_bit",
            "tests/test_fmu_fuzz.py::test_fuzz_10000_cycles",
            "tests/test_fmu_valgrind.py::test_valgrind_finds_no_leak_or_invalid_access",
            "tests/test_fmu_build.py::test_fmpy_validation_finds_no_problem",
            "tests/test_layers.py::test_no_module_imports_a_layer_above_its_own_or_a_peer",
            "tests/test_lint.py::test_ruff_check_is_clean",
        ),
        ("reference/fmus.md#how-the-fmus-are-tested",),
        ("No independent implementation of the MuJoCo Kobuki: the Python and C loops share the model file and MuJoCo.",),
    ),
    Factor(
        "Calculation verification",
        "Are the discretisation and solver errors of these runs small enough for the verdicts?",
        (
            "`tfl-harness step-study` runs each case of the library on each MuJoCo level it lists at physics steps of "
            "0.5, 1 and 2 ms and reports, per run, whether every verdict is the same as at the model's 1 ms, how far "
            "each margin moves and how far the trajectories part: its table is on the field-model page.",
            "Runs repeat to the bit (the field level, a reset FMU plant), the FMU's time is counted in steps "
            "(never a sum of roundings), and the MuJoCo ideal level stays within 2 cm of the kinematic model.",
        ),
        (
            "tests/test_step_study.py::test_the_reference_step_compares_equal_to_itself_and_another_step_moves_the_run",
            "tests/test_step_study.py::test_the_command_writes_its_table_and_json",
            "tests/test_mujoco_plant.py::test_field_level_is_repeatable_to_the_bit",
            "tests/test_mujoco_plant.py::test_ideal_agrees_with_kinematic_within_2_cm",
            "tests/test_kobuki_fmu.py::test_a_reset_plant_runs_its_run_again_to_the_bit",
            "tests/test_fmu_fuzz.py::test_the_step_count_does_not_overflow_the_time",
            "tests/test_run_loop.py::test_cross_track_equals_the_controllers_own_bit_for_bit",
        ),
        ("field-model.md#calculation-verification-the-physics-step",),
        (
            "The step study is a command, not a test of the default run (about 3 min on 2 cores): its table is "
            "dated, and a change of the model is checked against it only when the command is run again.",
            "The close calls it finds (a verdict moved by the finer step) are within the discretisation's own error: "
            "not resolved by the physics step.",
        ),
    ),
    Factor(
        "Model form",
        "Does the model's form (physics, kinematics, the base's firmware) capture what decides the verdicts?",
        (
            "The MuJoCo Kobuki is one MJCF file; the field level adds the base's command path (latency, "
            "kobuki_core's or the TurtleBot smoother, the wheel-speed saturation), the encoders, odometry and a gyro.",
            "Each published number of the robot (top speed and turn rate, wheel geometry, encoder resolution, the "
            "smoothers' limits, the gyro's error curve) is met by the model and checked by a test: the table of the "
            "field-model page.",
        ),
        (
            "tests/test_field_model.py::test_top_speed_is_the_published_0_70_m_per_s",
            "tests/test_field_model.py::test_top_turn_rate_is_the_published_180_deg_per_s",
            "tests/test_field_model.py::test_smoother_ramps_at_the_published_limits",
            "tests/test_field_model.py::test_in_place_rotation_error_is_the_published_curve",
            "tests/test_mujoco_plant.py::test_base_command_is_kobuki_cores",
            "tests/test_mujoco_plant.py::test_encoder_resolution",
            "tests/test_kobuki_field.py::test_the_smoother_is_kobuki_models_exactly",
        ),
        ("field-model.md#published-values-the-models-and-the-tests", "field-model.md#the-levels"),
        (
            "No measured trajectory of the field robot: the paper's Fig. 7 and 8 are qualitative (a reversal, a "
            "reached goal), so the model form is checked against published specifications, not against runs.",
            "Wheel-ground contact, friction and the wheel-speed step response are not validated against a measured Kobuki.",
        ),
    ),
    Factor(
        "Model inputs",
        "Are the model's parameter values known, and their uncertainty characterised?",
        (
            "Every field-model parameter's default says what it rests on; those not published are uncertain keys "
            "with ranges (`plant.uncertain`), each range bounded by the key's own schema bounds.",
            "The default latency is the base's measured dead time.",
        ),
        (
            "tests/test_field_model.py::test_default_latency_is_the_measured_dead_time",
            "tests/test_field_model.py::test_schema_bounds_are_the_code_bounds",
            "tests/test_uncertainty.py::test_the_uncertain_ranges_are_the_plant_keys_own",
        ),
        ("field-model.md#what-is-not-published", "uncertainty.md#the-field-levels-default-uncertainty"),
        (
            "The latency range rests on one reported value and an assumed network delay; the wheel-lag range has no "
            "published source.",
        ),
    ),
    Factor(
        "Test samples and test conditions",
        "Are the comparator's samples and conditions (the paper's experiments) known and reproduced?",
        (
            "The paper's runs are shipped cases: the waypoints of its figures (the turns checked to the degree), "
            "its gains, speed and switching radius; the simulated figures on the kinematic level, the robot's on "
            "the field level over a population of plausible robots.",
        ),
        (
            "tests/test_geometry.py::test_fig7_turn_is_92_86_deg",
            "tests/test_geometry.py::test_fig56_turn_is_minus_102_37_deg",
            "tests/test_fmu_ssp.py::test_ssp_reproduces_the_kinematic_outcome_of_the_paper_cases",
        ),
        ("findings.md#on-the-mujoco-kobuki", "uncertainty.md#the-papers-runs-across-the-plausible-kobukis"),
        (
            "The paper's test conditions beyond its figures (the floor, the robot's battery and load, the Wi-Fi's "
            "delay) are not published: they are the uncertain inputs above.",
        ),
    ),
    Factor(
        "Equivalence of inputs and outputs",
        "Do the implementations that make a verdict take the same inputs and give the same outputs?",
        (
            "Python = C = FMU, bit for bit: TFL's Python law and its C core, the FMUs (FMI 2.0 and 3.0) against "
            "the Python controller, the pursuit followers' C cores and FMUs against their Python twins, the "
            "field level's C control period and the Kobuki plant FMU against the Python MuJoCo loop, the MuJoCo "
            "levels' run loop in C against the Python run loop (goals, ends, unreachable stops, divergence), "
            "numpy's random streams in C; a foreign FMU of the contract gives its Python twin's verdicts on the "
            "whole library.",
            "Two FMI engines agree: fmpy and libcosim (the SSP of each MuJoCo level gives the harness's verdict); "
            "a plain C driver loads the FMU with dlopen alone.",
        ),
        (
            "tests/test_controller.py::test_the_stepper_is_control_step_bit_for_bit",
            "tests/test_controller.py::test_the_supervisor_state_is_c_s_tfl_supervisor",
            "tests/test_fmu_backtoback.py::test_fmu_trajectory_equals_python_within_1e9_at_every_step",
            "tests/test_kobuki_fmu.py::test_the_fmu_plant_runs_as_the_python_loop_bit_for_bit",
            "tests/test_kobuki_fmu.py::test_fmu2_controller_with_the_fmu_plant_judges_as_the_python_run",
            "tests/test_kobuki_field.py::test_the_c_loop_is_the_python_loop_bit_for_bit",
            "tests/test_closed_loop.py::test_the_c_loop_runs_the_python_loops_rows_over_goals_ends_and_stops",
            "tests/test_kobuki_field.py::test_pcg64_is_numpys_state_and_raw_output",
            "tests/test_pursuit.py::test_the_c_core_is_the_python_bit_for_bit_over_whole_runs",
            "tests/test_pursuit_fmu.py::test_the_fmu_gives_its_python_twins_commands_bit_for_bit",
            "tests/test_foreign_fmu.py::test_the_foreign_fmu_gives_its_python_twins_verdicts_on_the_whole_library",
            "tests/test_kobuki_fmu.py::test_libcosim_runs_the_ssp_to_fmpys_verdict",
            "tests/test_kobuki_fmu.py::test_a_c_driver_loads_it_with_dlopen_alone",
        ),
        ("reference/fmus.md#how-the-fmus-are-tested",),
        ("OMSimulator is not run: it has no wheel on PyPI, so the SSP's third engine is untested.",),
    ),
    Factor(
        "Output comparison",
        "How do the model's outputs compare with the comparator's, and with what uncertainty?",
        (
            "The comparator's outputs are qualitative (Fig. 7 reverses on a segment, Fig. 8 reaches its goal): "
            "the harness states each as the share of plausible robots on which it holds, over the uncertain box, "
            "with the sensitivity of each verdict to each uncertain parameter and its intervals.",
            "Every margin has the sign of its verdict, so a share is a count of robots, not a fit.",
            "No bound is fitted to the robots it judges: where a level cannot claim the nominal robot's bounds "
            "(Fig. 8's millimetre bounds on the field robots) it clears them, and `run` still judges every robot "
            "by them and reports their share beside the verdict (10 of 64 robots meet all of them at once).",
        ),
        (
            "tests/test_uncertainty.py::test_readme_fig7_reverses_on_117_of_128_plausible_kobukis_and_never_without_a_smoother",
            "tests/test_reported_criteria.py::test_each_share_is_the_count_of_robots_whose_own_run_meets_the_bound",
            "tests/test_uncertainty.py::test_a_robot_re_run_alone_gives_the_same_outcome",
            "tests/test_verdicts.py::test_every_margin_in_the_library_has_the_sign_of_its_result",
            "tests/test_sensitivity.py::test_the_summary_never_ranks_what_its_intervals_do_not_support",
        ),
        (
            "uncertainty.md#the-papers-runs-across-the-plausible-kobukis",
            "uncertainty.md#sensitivity-which-parameter-decides-a-verdict",
        ),
        ("No quantitative comparison: without measured trajectories there is no error between model and robot to state.",),
    ),
    Factor(
        "Applicability",
        "Are the quantities and the validation relevant to the question asked (does TFL reverse, reach its goal)?",
        (
            "The verdicts are the paper's own quantities (direction per segment, goal reached, deviation from the "
            "path), judged by the same supervisor the paper specifies; the field level sees what the robot sees "
            "(odometry, the gyro) rather than the true pose.",
            "The levels say which plant key each honours, so a verdict is stated only where its inputs act.",
        ),
        (
            "tests/test_corner.py::test_none_is_the_papers_supervisor",
            "tests/test_verdicts.py::test_the_stop_is_sound_the_unstopped_run_never_enters_the_circle",
            "tests/test_run_to_rest.py::test_the_field_robot_coasts_its_latency_on_and_comes_to_rest",
        ),
        ("reference/levels.md", "findings.md"),
        ("Validated for the Kobuki and the paper's corners only: another robot, speed range or floor is outside it.",),
    ),
)

#: NASA-STD-7009A's factors beyond verification and validation (above), shorter.
NASA_FACTORS = (
    Factor(
        "Input pedigree",
        "Where do the inputs come from, and can they be traced?",
        (
            "Each published value names its source; every report and campaign folder's manifest.json gives the "
            "SHA-256 of every input (case, campaign or spec, base case, MJCF model, FMUs) and output, the versions "
            "of the harness, MuJoCo, numpy, SALib, fmpy and Python, and the time.",
        ),
        (
            "tests/test_manifest.py::test_a_run_report_hashes_its_case_and_an_edit_changes_the_hash",
            "tests/test_manifest.py::test_a_sweep_folder_and_its_report_hold_manifests_and_a_resume_rewrites_it",
        ),
        ("field-model.md#published-values-the-models-and-the-tests", "reference/report.md"),
        ("The manifest is a checksum list, not a signature: whoever rewrites a file can rewrite its hash.",),
    ),
    Factor(
        "Results uncertainty",
        "How uncertain are the results, from the inputs' uncertainty?",
        ("Populations over the uncertain box give each verdict's share; Sobol' or Morris indices give each parameter's part.",),
        ("tests/test_uncertainty.py::test_a_population_is_judged_over_its_robots",),
        ("uncertainty.md#the-population",),
        ("The shares are over a box of ranges, not over a distribution measured on real robots.",),
    ),
    Factor(
        "Results robustness",
        "How sensitive are the results to the model's parameters and numerics?",
        (
            "The sensitivity analysis ranks the parameters only where its intervals allow; the step study "
            "checks the verdicts against the physics step; falsification searches for the scenarios that break a "
            "requirement.",
        ),
        (
            "tests/test_sensitivity.py::test_a_ranking_is_resolved_only_where_the_intervals_allow",
            "tests/test_falsify.py::test_cma_falsifies_the_corner_space_and_the_case_it_writes_fails",
        ),
        ("uncertainty.md#when-the-indices-are-findings-and-when-they-are-not", "reference/falsification.md"),
    ),
    Factor(
        "Use history",
        "Has the model been used successfully before on similar questions?",
        ("The kinematic level reproduces the paper's simulated figures; the MuJoCo Kobuki is new with the harness.",),
        ("tests/test_fmu_ssp.py::test_ssp_reproduces_the_kinematic_outcome_of_the_paper_cases",),
        ("findings.md",),
        ("No use history of the MuJoCo Kobuki beyond this harness.",),
    ),
)


def named_tests() -> list[str]:
    """Every test node id the tables name, in order, once."""
    return list(dict.fromkeys(t for f in (*FACTORS, *NASA_FACTORS) for t in f.tests))


def named_pages() -> list[str]:
    """Every page link the tables give (`page.md` or `page.md#anchor`), in order, once."""
    return list(dict.fromkeys(p for f in (*FACTORS, *NASA_FACTORS) for p in f.pages))
