"""The whole lab in one diagram: it builds, short builds place within 3 mm, and the
full builds stand (slow)."""

import json

import pytest

from drake_bridge.design import get_design
from drake_bridge.design.bridge import BridgeDesign, lab_design
from drake_bridge.task.build import build, build_diagram


def first(design_name: str, n: int) -> BridgeDesign:
    d = get_design(design_name)
    return BridgeDesign(d.name, d.placements[:n], d.centre_xy)


def test_the_diagram_builds_from_the_default_scenario(default_scenario, full_calibration):
    h = build_diagram(default_scenario, get_design("lab"), calibration=full_calibration)
    names = {h.diagram.GetSubsystemByName(n).get_name() for n in
             ("perception", "bridge_planner", "outcome_recorder", "arm_controller",
              "suction_cup", "camera_lens", "side_camera")}
    assert len(names) == 7
    assert h.planner.GetInputPort("detections").HasValue(
        h.planner.GetMyContextFromRoot(h.diagram.CreateDefaultContext()))


def test_a_short_build_places_both_sticks_within_3_mm(default_scenario, full_calibration,
                                                     tmp_path):
    report = build(default_scenario, first("lab", 2), out_dir=tmp_path)
    assert report.sticks_placed == 2 and report.stands
    assert all(p["error_mm"] < 3.0 for p in report.placements)
    for p in report.placements:                  # re-observed: the arm and the camera agree
        assert abs(p["camera"]["y"] - p["released"]["y"]) < 0.002
        assert abs(p["released"]["z"] - p["design"]["z"]) < 0.003
    for name in ("report.json", "moves.json", "scenario.yaml", "camera.png", "final.png",
                 "summary.png"):
        assert (tmp_path / name).is_file()
    assert report.sim_time_s > 15.0 and report.stop_reason == "built"
    # moves.json holds what was sent to the arm: both cycles, as executed.
    from drake_bridge.motion.trajectory_io import load_moves
    moves, header = load_moves(tmp_path / "moves.json")
    assert [m.name for m in moves] == ["place_0", "place_1"]
    assert [kind for _, kind, _ in header["sent"]] == ["place", "place"]
    assert moves[1].start_time >= moves[0].end_time - 1e-9
    assert "moves" not in json.loads((tmp_path / "report.json").read_text())
    # The run's own scenario, as it ran: it loads back to the same scenario.
    from drake_bridge.scenario import load_scenario
    assert load_scenario(tmp_path / "scenario.yaml") == default_scenario


def test_a_seeded_run_writes_the_scenario_it_ran(default_scenario, full_calibration, tmp_path):
    from drake_bridge.scenario import load_scenario
    from drake_bridge.sessions.perceive import with_seed

    build(default_scenario, first("lab", 1), seed=4, out_dir=tmp_path)
    assert load_scenario(tmp_path / "scenario.yaml") == with_seed(default_scenario, 4)


def test_the_same_seed_gives_the_same_run(default_scenario, full_calibration):
    a = build(default_scenario, first("lab", 1), seed=3)
    b = build(default_scenario, first("lab", 1), seed=3)
    assert a.placements == b.placements and a.sim_time_s == b.sim_time_s


@pytest.mark.slow
def test_the_lab_design_stands_with_six_levels(tmp_path, allow_meshcat):
    report = build(None, "lab", out_dir=tmp_path, html=True)
    assert report.stands and report.levels == 6 and report.span_mm >= 235.0, \
        report.outcome_line()
    # The replay of the whole build opens quickly: at most 5 MB (Drake's own recording of
    # every body at 64 Hz was 26-50 MB).
    assert (tmp_path / "replay.html").stat().st_size <= 5_000_000


@pytest.mark.slow
def test_the_optimal_design_stands_with_its_span():
    report = build(None, "optimal")
    assert report.stands and report.span_mm >= 283.0, report.outcome_line()


@pytest.mark.slow
def test_the_lab_pipeline_builds_the_lab_bridge_in_the_closed_loop():
    """The lab's own pipeline (the report's yaw method and planar calibration, 5-6 mm off
    at the table), closed loop: it regrasps, every stick lands with one common offset,
    and the bridge stands at its design's span (issue 15: within 5 mm; measured 241.1 of
    241.0 mm, each stick within 0.5 mm of the build's median error)."""
    import statistics

    from drake_bridge.task.build import BuildOptions
    from drake_bridge.task.state import REGRASP_PLACEMENT_ERROR

    report = build(None, "lab", options=BuildOptions(method="lab", calibration="lab"))
    assert report.regrasp and report.stands and report.levels == 6, report.outcome_line()
    assert abs(report.span_mm - get_design("lab").span_mm()) < 5.0, report.span_mm
    errors = [p["error_mm"] for p in report.placements]
    median = statistics.median(errors)
    assert max(abs(e - median) for e in errors) <= 1000 * REGRASP_PLACEMENT_ERROR, errors


@pytest.mark.slow
def test_the_longest_design_is_built_within_2_mm_of_its_span():
    # Issue 16's target for the robot's build: within 2 mm of the design (the full
    # pipeline places a stick within ~0.6 mm; the span adds the two bottom sticks' errors).
    from drake_bridge.design import get_design
    report = build(None, "longest")
    span = get_design("longest").span_mm()
    assert report.stands and report.sticks_placed == 11, report.outcome_line()
    assert abs(report.span_mm - span) < 2.0, (report.span_mm, span)


def test_a_build_writes_a_self_contained_meshcat_replay(default_scenario, full_calibration,
                                                        tmp_path, allow_meshcat):
    report = build(default_scenario, first("lab", 1), out_dir=tmp_path, html=True)
    html = (tmp_path / "replay.html").read_text()
    assert report.files["replay"].endswith("replay.html")
    assert 'src="http' not in html and len(html) > 1_000_000


def test_build_options_refuse_a_pipeline_they_do_not_know():
    from drake_bridge.errors import UsageError
    from drake_bridge.task.build import BuildOptions

    with pytest.raises(UsageError, match="BuildOptions.method must be one of robust, lab; "
                                         "got 'hough'"):
        BuildOptions(method="hough")
    with pytest.raises(UsageError, match="BuildOptions.calibration must be one of lab, full"):
        BuildOptions(calibration="none")
    with pytest.raises(UsageError, match="BuildOptions.loop must be one of closed, open"):
        BuildOptions(loop="half")


def test_the_open_loop_builds_from_one_frame_without_measuring(default_scenario,
                                                               full_calibration):
    from drake_bridge.task.build import BuildOptions

    report = build(default_scenario, first("lab", 2), options=BuildOptions(loop="open"))
    assert report.loop == "open" and report.sticks_placed == 2 and report.stands
    assert all(p["error_mm"] < 3.0 for p in report.placements)
    assert all("camera" not in p for p in report.placements)   # nothing was measured
    assert report.stop_reason == "built"


def test_the_optimal_design_follows_the_pipelines_expected_error(default_scenario,
                                                                 monkeypatch):
    """robust + full keeps the +-2 mm design (its expected error, 1.2 mm, is less); the
    lab's pipelines ask for more margin, from their own calibrations' residuals, in
    either loop (regrasping, the re-plan asks a stage for the regrasp's 2 mm only)."""
    from drake_bridge.perception.calibration import expected_position_error
    from drake_bridge.sessions.calibration import calibration_for
    from drake_bridge.task import build as build_module
    from drake_bridge.task.build import BuildOptions, design_error_mm, resolve_design

    def lab_lab(**kw):
        return BuildOptions(method="lab", calibration="lab", **kw)

    good = design_error_mm(default_scenario, BuildOptions())
    lab_full = design_error_mm(default_scenario, BuildOptions(method="lab"))
    lab_closed = design_error_mm(default_scenario, lab_lab())
    assert good == 2.0
    expected = 1000 * expected_position_error(calibration_for(default_scenario, kind="lab"), "lab")
    assert lab_closed == pytest.approx(expected, abs=0.05) and lab_closed > lab_full > good
    assert design_error_mm(default_scenario, lab_lab(loop="open")) == lab_closed
    asked = []
    monkeypatch.setattr(build_module, "get_design",
                        lambda name, error_mm=2.0: asked.append(error_mm) or lab_design())
    design = resolve_design(default_scenario, "optimal", lab_lab())
    assert asked == [lab_closed] and design.notes["design_error_mm"] == lab_closed
    resolve_design(default_scenario, "optimal", BuildOptions(design_error_mm=4.0))
    assert asked[-1] == 4.0


def test_the_regrasp_is_on_where_the_pipelines_error_could_tip_a_stick(default_scenario):
    """auto: on for the lab's calibration (two sticks each 12-16 mm off, in opposite
    directions, are half a width apart), off for the full one; closed loop only."""
    from drake_bridge.perception.calibration import expected_position_error
    from drake_bridge.sessions.calibration import calibration_for
    from drake_bridge.task.build import BuildOptions, regrasp_needed

    def error(method, kind):
        return expected_position_error(calibration_for(default_scenario, kind=kind), method)

    assert regrasp_needed(error("lab", "lab")) and regrasp_needed(error("robust", "lab"))
    assert not regrasp_needed(error("lab", "full")) and not regrasp_needed(error("robust", "full"))
    design = lab_design()
    for options, on in ((BuildOptions(method="lab", calibration="lab"), True),
                        (BuildOptions(method="lab", calibration="lab", loop="open"), False),
                        (BuildOptions(method="lab", calibration="lab", regrasp="off"), False),
                        (BuildOptions(regrasp="on"), True), (BuildOptions(), False)):
        h = build_diagram(default_scenario, design, options)
        assert h.planner.context.cfg.regrasp is on, options


def test_a_design_error_is_checked_and_only_for_the_optimal_design(default_scenario):
    from drake_bridge.errors import UsageError
    from drake_bridge.task.build import BuildOptions, resolve_design

    with pytest.raises(UsageError, match=r"design_error_mm \(--design-error-mm\) must be in "
                                         r"\[0\.5, 30\] mm; got 0\.1"):
        BuildOptions(design_error_mm=0.1)
    with pytest.raises(UsageError, match="applies to the optimal and longest designs only; "
                                         "got the design 'lab'"):
        resolve_design(default_scenario, "lab", BuildOptions(design_error_mm=5.0))
