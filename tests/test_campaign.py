"""Campaign bookkeeping: what a set of trials adds up to, and its figure."""

from drake_bridge.task.campaign import plot_campaign, summarize


def trial(design, seed, span, failure=""):
    return {"design": design, "seed": seed, "stands": not failure, "levels": 6,
            "span_mm": span, "sticks_placed": 11, "failure": failure, "sim_time_s": 120.0,
            "wall_time_s": 110.0}


def test_summary_counts_success_spans_and_failure_seeds(tmp_path):
    trials = [trial("lab", 0, 240.0), trial("lab", 1, 241.0), trial("lab", 2, 0.0, "fell"),
              trial("lab", 3, 0.0, "empty_pick"), trial("optimal", 0, 327.0)]
    s = summarize(trials)
    assert s["lab"]["trials"] == 4 and s["lab"]["stood"] == 2
    assert s["lab"]["success_rate"] == 0.5 and s["lab"]["span_mm"]["median"] == 240.5
    assert s["lab"]["failures"] == {"fell": {"count": 1, "seeds": [2]},
                                    "empty_pick": {"count": 1, "seeds": [3]}}
    assert s["optimal"]["success_rate"] == 1.0
    path = plot_campaign(tmp_path / "campaign.png", s)
    assert path.stat().st_size > 10_000


def first_run(args):
    _, design, seed, _, method, calibration, loop, _, _ = args
    assert (method, calibration, loop) == ("robust", "full", "closed")
    return trial(design, seed, 240.0 + seed, "fell" if seed == 1 else "")


def second_run(args):
    return dict(first_run(args), run="second")


def test_a_campaign_keeps_every_finished_trial_and_resumes(tmp_path, monkeypatch,
                                                           full_calibration):
    import io
    import json

    from drake_bridge.task import campaign

    monkeypatch.setattr(campaign, "_trial", first_run)  # (the workers are forked)
    data = campaign.run_campaign(3, ["lab"], workers=1, out_dir=tmp_path, stream=io.StringIO())
    assert data["complete"] and data["trials_done"] == 3
    assert data["designs"]["lab"]["failures"] == {"fell": {"count": 1, "seeds": [1]}}
    assert (tmp_path / "campaign.png").is_file()
    # As if interrupted after two trials: campaign.json holds them, not complete.
    saved = json.loads((tmp_path / "campaign.json").read_text())
    saved["trials"] = saved["trials"][:2]
    (tmp_path / "campaign.json").write_text(json.dumps(saved))
    monkeypatch.setattr(campaign, "_trial", second_run)
    data = campaign.run_campaign(3, ["lab"], workers=1, out_dir=tmp_path, stream=io.StringIO(), resume=True)
    assert data["complete"] and [t.get("run") for t in data["trials"]] == [None, None, "second"]
    on_disk = json.loads((tmp_path / "campaign.json").read_text())
    assert on_disk["complete"] and on_disk["trials_done"] == 3
    # Each run says which code ran it: this checkout's commit ("+modified" if edited).
    import subprocess
    from pathlib import Path
    head = subprocess.run(["git", "-C", str(Path(campaign.__file__).resolve().parents[2]),
                           "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    commits = [r["commit"] for r in on_disk["runs"]]
    assert len(commits) == 2 and all(
        (c is None) if head.returncode else c.split("+")[0] == head.stdout.strip()
        for c in commits), commits


def matrix_run(args):
    label, design, seed, _, method, calibration, loop, disturbances, replan = args
    assert label == f"{design} {method}+{calibration} {loop}" + (
        "" if replan == "on" else f" replan {replan}") + (
        "" if disturbances == "none" else f" {disturbances}")
    fell = method == "lab" and loop == "open" and seed == 1
    return dict(trial(design, seed, 240.0 + seed, "fell" if fell else ""), cell=label,
                perception=method, calibration=calibration, loop=loop,
                placement_error_mm=[1.0 + seed, 2.0])


def test_a_matrix_campaign_runs_every_cell_for_the_same_seeds(tmp_path, monkeypatch,
                                                              full_calibration):
    import io

    from drake_bridge.task import campaign

    path = tmp_path / "ablation.yaml"
    path.write_text("trials: 2\nfirst_seed: 0\ndesigns: [lab]\n"
                    "pipelines: [lab+lab, robust+full]\nloops: [open, closed]\n"
                    "extra: [{design: lab, pipeline: robust+full, disturbances: lab}]\n")
    m = campaign.load_matrix(path)
    assert len(m.cells()) == 5
    monkeypatch.setattr(campaign, "_trial", matrix_run)
    monkeypatch.setattr("drake_bridge.sessions.calibration.calibration_for",
                        lambda scenario, kind: full_calibration)
    data = campaign.run_campaign(m.trials, [], workers=1, out_dir=tmp_path / "out", stream=io.StringIO(),
                                 cells=m.cells())
    assert data["complete"] and data["trials_done"] == 10
    assert sorted(data["designs"]) == ["lab lab+lab closed", "lab lab+lab open",
                                       "lab robust+full closed", "lab robust+full closed lab",
                                       "lab robust+full open"]
    assert data["designs"]["lab lab+lab open"]["failures"] == {"fell": {"count": 1,
                                                                        "seeds": [1]}}
    assert data["designs"]["lab robust+full closed"]["placement_error_mm"]["placements"] == 4
    assert data["perception"] == "matrix" and len(data["cells"]) == 5
    # A resume with a single pipeline is refused: it would not keep the matrix's cells.
    import pytest

    from drake_bridge.errors import UsageError
    with pytest.raises(UsageError, match="--resume"):
        campaign.run_campaign(2, ["lab"], workers=1, out_dir=tmp_path / "out", stream=io.StringIO(),
                              resume=True)


def test_a_matrix_runs_the_closed_loop_with_the_replan_on_and_off(tmp_path):
    """replans: [on, off] doubles the closed loop's cells (the open loop never re-plans);
    each cell's trials carry their replan to the build."""
    from drake_bridge.task.campaign import Job, load_matrix

    path = tmp_path / "replan.yaml"
    path.write_text("trials: 1\ndesigns: [optimal]\npipelines: [robust+full]\n"
                    "loops: [open, closed]\nreplans: [on, off]\n")
    cells = load_matrix(path).cells()
    assert [c.label(True) for c in cells] == ["optimal robust+full open",
                                              "optimal robust+full closed",
                                              "optimal robust+full closed replan off"]
    assert [c.replan for c in cells] == ["on", "on", "off"]
    assert Job("c", "lab", 0, None, "robust", "full", "closed", "none").replan == "on"


def test_a_matrix_file_with_a_bad_field_is_one_line_naming_it(tmp_path):
    import re

    import pytest

    from drake_bridge.errors import UsageError
    from drake_bridge.task.campaign import load_matrix

    for text, needle in (("pipelines: [lab+best]\n", "pipelines must be PERCEPTION+CALIBRATION"),
                         ("loops: [half]\n", "loops must be one of closed, open"),
                         ("replans: [maybe]\n", "replans must be one of on, off"),
                         ("trials: 0\n", "trials must be an integer >= 1"),
                         ("seeds: 3\n", "unknown field 'seeds'"),
                         ("designs: []\n", "designs must be a non-empty list"),
                         ("disturbances: [storm]\n", "disturbances must be among none, lab"),
                         ("extra: [{pipeline: lab+lab}]\n", "extra[0] needs a design")):
        path = tmp_path / "m.yaml"
        path.write_text(text)
        with pytest.raises(UsageError, match=re.escape(needle)):
            load_matrix(path)


def test_a_trial_says_which_machine_ran_it():
    """Host name always; the Ray node only in a Ray worker (the multi-node test in
    test_backends.py sees two)."""
    import socket

    from drake_bridge.task import campaign

    assert campaign._where() == {"host": socket.gethostname(), "ray_node": None}


def test_a_build_that_placed_every_stick_and_fell_is_a_fall_whatever_it_said_before():
    """The outcome counts the sticks still at their targets (6 of 11 after the towers came
    down); the planner's stop reason says every stick was placed: a fall, not the last
    event of the build (measured: lab + lab, optimal, seeds 1, 3, 6 were filed as
    `aligned_stick`)."""
    from types import SimpleNamespace

    from drake_bridge.task.campaign import _failure_kind

    def report(stop_reason, placed, events=("aligned_stick", "regrasp")):
        return SimpleNamespace(stands=False, sticks_placed=placed, sticks_total=11,
                               stop_reason=stop_reason,
                               events=[{"kind": k} for k in events])

    assert _failure_kind(report("built", 6)) == "fell"
    assert _failure_kind(report("the towers fell", 1, ("bridge_fell",))) == "bridge_fell"
    # Otherwise the last fault (events.EventKind): what the planner did about one is not.
    assert _failure_kind(report("no stick left", 4, ("empty_pick", "no_stick", "aligned_stick",
                                                     "regrasp"))) == "no_stick"
    assert _failure_kind(report("no stick left", 4)) == "fell"   # no fault said at all


def test_every_event_kind_is_registered_once_with_its_meaning():
    from drake_bridge.task.events import EventKind

    assert len({k.value for k in EventKind}) == len(EventKind)
    assert all(k.meaning and isinstance(k.fault, bool) for k in EventKind)
    assert EventKind("no_stick").fault and not EventKind("replanned").fault
