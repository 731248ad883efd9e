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
    design, seed, _, method, calibration, loop = args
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
    data = campaign.run_campaign(3, ["lab"], 1, tmp_path, stream=io.StringIO())
    assert data["complete"] and data["trials_done"] == 3
    assert data["designs"]["lab"]["failures"] == {"fell": {"count": 1, "seeds": [1]}}
    assert (tmp_path / "campaign.png").is_file()
    # As if interrupted after two trials: campaign.json holds them, not complete.
    saved = json.loads((tmp_path / "campaign.json").read_text())
    saved["trials"] = saved["trials"][:2]
    (tmp_path / "campaign.json").write_text(json.dumps(saved))
    monkeypatch.setattr(campaign, "_trial", second_run)
    data = campaign.run_campaign(3, ["lab"], 1, tmp_path, stream=io.StringIO(), resume=True)
    assert data["complete"] and [t.get("run") for t in data["trials"]] == [None, None, "second"]
    on_disk = json.loads((tmp_path / "campaign.json").read_text())
    assert on_disk["complete"] and on_disk["trials_done"] == 3
