"""The learning-curve checks: the reference passes, broken code fails, and the band is current."""

import json
import math

import pytest

from grader import curves, evaluate
from grader.curves import BANDS, CURVE_CHECKS, CURVE_POINTS, ENVS, SEEDS, judge, train_all
from grader.grade import LABS, grade
from grader.implementations import materialise
from grader.make_results import band_of

from .helpers import ROOT, run_script


def test_points_sum_per_lab_and_each_lab_has_a_check_on_each_of_its_envs():
    for lab in LABS:
        assert sum(c.points for c in CURVE_CHECKS if c.lab == lab) == CURVE_POINTS
        assert {c.name for c in CURVE_CHECKS if c.lab == lab} == {
            f"{lab}/curve/{env_id}" for env_id in curves.lab_envs(lab)
        }
    # The lesson labs share two discrete-action envs and one continuous; whole points each.
    assert curves.lab_envs("ppo") == ["CartPole-v1", "LunarLander-v3", "InvertedPendulum-v5"]
    assert [curves.points("ppo", e) for e in curves.lab_envs("ppo")] == [12, 8, 10]


def test_the_band_was_made_with_the_current_settings():
    bands = curves.load_bands(LABS)  # raises if any setting drifted
    for lab in LABS:
        for env_id in curves.lab_envs(lab):
            band = bands["labs"][lab][env_id]
            assert band["settings"] == curves.settings(lab, env_id)
            assert band["evaluation"] == curves.evaluation(lab, env_id)
            assert band["threshold"] == pytest.approx(curves.threshold(band["stats"]))


def test_the_band_is_what_the_committed_reference_runs_give():
    bands = json.loads(BANDS.read_text())
    for lab in LABS:
        for env_id in curves.lab_envs(lab):
            assert band_of(lab, env_id)["stats"] == pytest.approx(
                bands["labs"][lab][env_id]["stats"]
            )


def test_a_stale_band_stops_the_grader_with_the_command_to_fix_it(monkeypatch):
    changed = {**ENVS, "CartPole-v1": {**ENVS["CartPole-v1"], "every_lab": {"epochs": 21}}}
    monkeypatch.setattr(curves, "ENVS", changed)
    with pytest.raises(curves.StaleBandsError, match="python -m grader.make_results"):
        curves.load_bands(["ppo"])


BAND = {"mean": 300.0, "sd": 30.0, "stats": [300.0] * 20, "threshold": 250.0}


def fake_runs(*scores, epochs=20):
    return [{"returns": [500.0] * epochs, "seconds": 1.0, "score": s} for s in scores]


def test_judge_averages_the_seeds_against_the_threshold():
    passed, message = judge("ppo", "CartPole-v1", fake_runs(240, 260, 270), BAND)
    assert passed and "256.7" in message and "≥ 250.0" in message
    passed, message = judge("ppo", "CartPole-v1", fake_runs(200, 260, 270), BAND)
    assert not passed and "learns more slowly" in message


def test_the_score_is_what_the_grader_measured_not_what_the_run_reported():
    # fake_runs report AverageEpRet 500 every epoch; the evaluated scores decide.
    passed, message = judge("ppo", "CartPole-v1", fake_runs(100, 120, 110), BAND)
    assert not passed and "110.0" in message and "AverageEpRet was 500.0" in message


def test_epochs_without_a_finished_episode_are_skipped_and_all_nan_fails():
    assert curves.learning_score([math.nan, 10.0, 20.0]) == 15.0
    assert evaluate.run_score([[10.0, 20.0], [30.0, 40.0]]) == 25.0
    assert evaluate.run_score([[math.nan, 10.0]]) == -math.inf
    runs = [{"returns": [math.nan] * 20, "score": -math.inf}] * 3
    passed, _ = judge("ppo", "CartPole-v1", runs, BAND)
    assert not passed


def test_judge_reports_the_failure_not_the_runs_skipped_because_of_it():
    runs = [
        {"error": "not run: seed 1000 failed already", "skipped": True},
        {"error": "CartPole-v1, seed 1001: ZeroDivisionError: boom (line 3, in update_rule)"},
        *fake_runs(300),
    ]
    passed, message = judge("ppo", "CartPole-v1", runs, BAND)
    assert not passed and "ZeroDivisionError" in message


def test_the_unfilled_labs_fail_every_curve_check_quickly():
    graded = grade(ROOT / "labs", labs=LABS, only="curves")
    assert len(graded) == len(CURVE_CHECKS)
    assert all(not g.result.passed and "not written yet" in g.result.message for g in graded)
    assert not any(g.result.picture for g in graded)  # no policy was played: nothing to draw


def hanging_ppo(tmp_path):
    source = (ROOT / "solutions" / "ppo.py").read_text()
    source = source.replace(
        "def update_rule(",
        "def update_rule(*args, **kwargs):\n    while True:\n        pass\n\n\ndef _unused(",
        1,
    )
    (tmp_path / "ppo.py").write_text(source)
    return tmp_path / "ppo.py"


def hanging_jobs(tmp_path) -> list[dict]:
    """A hanging PPO's checks on two envs, each seed with an 8 CPU-second limit."""
    path = hanging_ppo(tmp_path)
    return [
        dict(curves.make_job("ppo", path, env_id, seed), cpu_s=8, batch=env_id)
        for env_id in ("CartPole-v1", "InvertedPendulum-v5")
        for seed in SEEDS
    ]


def test_a_hanging_update_is_stopped_at_its_cpu_limit_and_fails_that_check(tmp_path):
    results = train_all(hanging_jobs(tmp_path), procs=1)
    # One limit per check, not one per seed: the check's other seeds never start. Without
    # proof that the code hangs, the other env is still graded, and fails on its own limit.
    for first in (0, len(SEEDS)):
        assert "more than its limit of 8, and was stopped" in results[first]["error"]
        assert all(r.get("skipped") for r in results[first + 1 : first + len(SEEDS)])


def test_a_proven_hang_skips_the_rest_of_its_lab(tmp_path):
    # proven_hangs: the numbers checks saw update_rule hang.
    results = train_all(hanging_jobs(tmp_path), procs=1, proven_hangs={"ppo"})
    assert "more than its limit of 8" in results[0]["error"]
    assert all(r.get("skipped") for r in results[1:])
    assert "an earlier ppo run hung" in results[len(SEEDS)]["error"]


def test_a_run_that_waits_instead_of_computing_is_stopped_and_skips_its_lab(tmp_path, monkeypatch):
    source = (ROOT / "solutions" / "ppo.py").read_text()
    source = source.replace(
        "def update_rule(",
        "def update_rule(*args, **kwargs):\n    import time\n    time.sleep(10**6)\n\n\n"
        "def _unused(",
        1,
    )
    (tmp_path / "ppo.py").write_text(source)
    monkeypatch.setattr(curves, "STALL_S", 4.0)
    jobs = [
        dict(curves.make_job("ppo", tmp_path / "ppo.py", env_id, 1000), batch=env_id)
        for env_id in ("CartPole-v1", "InvertedPendulum-v5")
    ]
    results = train_all(jobs, procs=1)
    assert "did no computing for 4 s" in results[0]["error"]
    assert "an earlier ppo run hung" in results[1]["error"]


def short(job, epochs=3):
    return dict(
        job,
        settings={**job["settings"], "epochs": epochs},
        evaluation={**job["evaluation"], "epochs": [epochs - 1]},
    )


def test_seeds_trained_in_one_process_give_what_separate_processes_give():
    path = ROOT / "solutions" / "vpg.py"
    batched = [
        short(dict(curves.make_job("vpg", path, "CartPole-v1", seed), batch="b")) for seed in SEEDS
    ]
    alone = short(curves.make_job("vpg", path, "CartPole-v1", SEEDS[-1]))
    results = train_all([*batched, alone], procs=2)
    assert results[-2]["returns"] == results[-1]["returns"]
    assert results[-2]["evaluated"] == results[-1]["evaluated"]
    assert results[0]["returns"] != results[-1]["returns"]  # the seeds differ


def test_a_crash_in_a_later_seed_keeps_the_earlier_result_and_skips_the_rest(tmp_path):
    # The file is imported afresh for every run: the second import raises.
    flag = tmp_path / "imported_once"
    source = (ROOT / "solutions" / "vpg.py").read_text()
    (tmp_path / "vpg.py").write_text(
        f"import pathlib\n_flag = pathlib.Path({str(flag)!r})\n"
        "if _flag.exists():\n    raise RuntimeError('second run')\n_flag.touch()\n" + source
    )
    jobs = [
        short(dict(curves.make_job("vpg", tmp_path / "vpg.py", "CartPole-v1", seed), batch="b"))
        for seed in SEEDS
    ]
    first, second, third = train_all(jobs)
    assert "score" in first
    assert "RuntimeError: second run" in second["error"]
    assert third["skipped"] and f"seed {SEEDS[1]} failed already" in third["error"]


@pytest.mark.parametrize("name", ["ppo_no_minus", "vpg_no_minus"])
def test_a_mutant_that_unlearns_fails_the_cartpole_curve(name, tmp_path):
    lab = name.split("_")[0]
    graded = grade(materialise(name, tmp_path), labs=[lab], only="curves", envs=["CartPole-v1"])
    (g,) = graded
    assert g.check.name == f"{lab}/curve/CartPole-v1"
    assert not g.result.passed and "learns more slowly" in g.result.message


@pytest.mark.parametrize("lab", LABS)
def test_the_reference_passes_every_curve_check_at_the_grading_seeds(lab):
    # How well it learns is calibration's to measure (python -m grader.calibrate trains
    # solutions/ with the grading seeds, with the settings the grader uses now; a run made
    # with other settings is stale and reads as not run). The grading itself is smoke-tested
    # here by the CPU-hog test and the mutants on CartPole-v1.
    from grader import calibrate

    verdicts = calibrate.summarise([lab], ENVS)["implementations"][calibrate.reference_name(lab)]
    assert set(verdicts["curves"]) == set(curves.lab_envs(lab))
    for env_id, verdict in verdicts["curves"].items():
        assert verdict is not None, f"{lab} on {env_id}: not calibrated with today's settings"
        assert verdict["passed"], (lab, env_id, verdict)


def test_a_policy_that_never_moves_fails_every_curve_check():
    # The untrained policy (an update that never steps the policy) at the grading seeds,
    # trained by python -m grader.calibrate with today's settings: no env may let it pass.
    from grader import calibrate

    summary = json.loads((calibrate.OUT / "summary.json").read_text())
    for lab in LABS:
        verdicts = summary["implementations"][f"{lab}_policy_never_moves"]["curves"]
        assert set(verdicts) == set(curves.lab_envs(lab)), lab
        for env_id, verdict in verdicts.items():
            assert verdict is not None and not verdict["passed"], (lab, env_id, verdict)
    for key, rates in summary["false_failures"].items():
        assert rates["fresh_runs_failed"] == 0, key  # the reference itself never fails to run


def test_the_floors_are_what_the_still_policies_play_and_name_the_weak_checks():
    """results/calibration/floors.json (and its table in grader/README.md), from python -m
    grader.floors: the thresholds are the band's, CartPole's floors replay exactly (its
    still policies sample nothing, or sample from weights of exactly 1), and the checks a
    policy that learns nothing reaches are the ones curves.NO_LEARNING_PASSES declares."""
    from grader import floors

    committed = json.loads(floors.OUT.read_text())
    bands = json.loads(BANDS.read_text())["labs"]
    expected_keys = {f"{lab} {env_id}" for lab in LABS for env_id in curves.lab_envs(lab)}
    assert set(committed) == expected_keys
    for key, measured in committed.items():
        lab, env_id = key.split(" ")
        assert measured["threshold"] == bands[lab][env_id]["threshold"], key
    assert committed["ppo CartPole-v1"]["scores"] == floors.floor_scores("ppo", "CartPole-v1")
    weak = {
        curves.check_name(*key.split(" ")) for key, measured in committed.items()
        if not measured["tells"]
    }  # fmt: skip
    assert weak == curves.NO_LEARNING_PASSES
    assert floors.markdown(committed) in floors.README.read_text()


def test_the_calibration_summary_is_what_its_runs_give():
    # results/calibration/summary.json (and grader/README.md's tables, from the same
    # summary): python -m grader.calibrate --no_train rewrites them from runs.jsonl.
    from grader import calibrate

    committed = json.loads((calibrate.OUT / "summary.json").read_text())
    assert committed == json.loads(json.dumps(calibrate.summarise(list(LABS), list(ENVS))))
    readme = calibrate.README.read_text()
    assert calibrate.markdown(committed, list(ENVS)) in readme


def test_cli_only_curves_for_one_lab(tmp_path):
    out = tmp_path / "results.json"
    result = run_script(
        "-m", "grader", "--only", "curves", "--lab", "vpg", "--out", out, cwd=ROOT, check=0
    )
    assert "vpg: 0 / 30" in result.stdout
    names = [t["name"] for t in json.loads(out.read_text())["tests"]]
    assert names == [f"vpg/curve/{env_id}" for env_id in curves.lab_envs("vpg")]


@pytest.mark.parametrize("lab", LABS)
def test_the_committed_reference_runs_are_what_the_reference_trains(lab, tmp_path):
    # The first epochs of seed 0 on the lab's first env (CartPole-v1 for most): a change to
    # solutions/ or to the training loop shows here; rerun python -m grader.make_results after.
    # Bit for bit only on a machine that results/machine.json says they reproduce on.
    from grader import make_results
    from spinup_lite.machine import reproduced_here

    here, which = reproduced_here()
    if not here:
        pytest.skip(f"{which}: another CPU's kernels round differently (a new machine is added "
                    "by python -m grader.make_results --verify)")  # fmt: skip
    assert make_results.reproduces(lab, tmp_path) == ""


def test_the_results_readmes_are_what_their_commands_write():
    # Both are generated (python -m grader.make_results --no_train, python -m
    # grader.lab_sheet --no_train); an edit by hand, or a stale table, fails here.
    from grader import lab_sheet, make_results

    bands = json.loads(BANDS.read_text())
    assert (ROOT / "results" / "README.md").read_text() == make_results.readme(bands)
    assert (ROOT / "results" / "lab_sheet" / "README.md").read_text() == lab_sheet.readme()


def test_every_cpu_limit_is_a_stated_factor_above_the_reference():
    # grader/data/reference_cpu.json: python -m grader.reference_cpu, on the machine it names.
    measured = json.loads(curves.REFERENCE_CPU.read_text())["labs"]
    for lab in LABS:
        for env_id in curves.lab_envs(lab):
            median = measured[lab][env_id]["median"]
            assert ENVS[env_id]["cpu_s"] >= curves.CPU_FACTOR * median, (lab, env_id, median)


@pytest.mark.slow
@pytest.mark.load
def test_a_curve_grade_is_the_same_beside_ten_cpu_hogs():
    # The limits are CPU time: a loaded machine makes grading slower, not different. One
    # lab on one env keeps it short (benchmarks/grading_under_load.py grades a whole lab).
    import importlib.util

    path = ROOT / "benchmarks" / "grading_under_load.py"
    spec = importlib.util.spec_from_file_location("grading_under_load", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)

    quiet = bench.curve_grading("reinforce", envs=["CartPole-v1"])
    with bench.hogs(10):
        loaded = bench.curve_grading("reinforce", envs=["CartPole-v1"])
    assert quiet["score"] == quiet["max_score"] > 0, quiet["messages"]
    assert loaded["checks"] == quiet["checks"], loaded["messages"]


def test_the_grader_prints_each_checks_settings_and_grades_nothing(capsys, tmp_path):
    from grader.__main__ import main

    out = tmp_path / "results.json"
    assert main(["--settings", "--lab", "ppo_mb", "--lab", "vpg", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    pendulum = text.split("  Pendulum-v1:")[1].split("\n  HalfCheetah")[0]
    assert "lam=0.95" in pendulum and "gamma=0.9," in pendulum and "steps_per_epoch=2048" in text
    assert "InvertedPendulum-v5: 10 points" in text and "pi_lr=0.02" in text
    assert not out.exists()


def test_each_curve_check_shows_its_picture_beside_the_report_and_in_results_json(tmp_path, capsys):
    """The student's evaluated curves against the band: a small PNG beside the local
    report (and the grader says where), and the same picture in the check's html output in
    results.json, its text escaped."""
    import base64
    import struct

    from grader.__main__ import said_where_pictures_are
    from grader.grade import pictures_folder, write_reports

    (graded,) = grade(ROOT / "solutions", labs=["vpg"], only="curves", envs=["CartPole-v1"])
    png = graded.result.picture
    assert graded.result.passed and png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) < 60_000
    width, height = struct.unpack(">II", png[16:24])
    assert width <= 640 and height <= 320
    out = tmp_path / "results.json"
    write_reports([graded], str(out))
    assert (pictures_folder(str(out)) / "vpg_CartPole-v1.png").read_bytes() == png
    said_where_pictures_are(out)
    assert f"{pictures_folder(str(out))}/ (vpg_CartPole-v1.png)" in capsys.readouterr().out
    (test,) = json.loads(out.read_text())["tests"]
    assert test["output_format"] == "html"
    assert base64.b64encode(png).decode() in test["output"]
    assert test["output"].startswith("<pre") and "± " in test["output"]


def test_the_pictures_of_a_big_assignment_keep_results_json_under_a_megabyte():
    from grader.checks import Result
    from grader.grade import Graded, gradescope_json

    picture = b"\x89PNG" + bytes(range(256)) * 160  # 40 kB, as large as a picture gets
    graded = [Graded(c, Result(False, "<b>&", picture=picture)) for c in CURVE_CHECKS * 2]
    report = json.dumps(gradescope_json(graded))
    assert len(report.encode()) < 1_000_000
    shown = [t for t in json.loads(report)["tests"] if t.get("output_format") == "html"]
    assert 10 <= len(shown) < len(graded)  # the first ones, until the budget is spent
    assert all("&lt;b&gt;&amp;" in t["output"] for t in shown)


def test_the_pictures_go_with_their_report_and_none_outlives_it(tmp_path):
    """Where a grading's reports are moved or copied (the gradebook's folder per student, a
    sealed grading's staging), its pictures go too; a report never keeps a picture of an
    earlier grading (a regrade with --only numbers, say)."""
    from grader.checks import Result
    from grader.grade import Graded, move_reports, pictures_folder, report_files, write_reports

    check = CURVE_CHECKS[0]
    lab, _, env_id = check.name.split("/")
    staging = tmp_path / ".alice.partial" / "results.json"
    write_reports([Graded(check, Result(True, "ok", picture=b"png"))], str(staging))
    out = tmp_path / "alice" / "results.json"
    move_reports(staging, out)
    staging.parent.rmdir()  # nothing of the report is left behind
    assert (pictures_folder(out) / f"{lab}_{env_id}.png").read_bytes() == b"png"
    write_reports([Graded(check, Result(False, "not run"))], str(out))
    assert not pictures_folder(out).exists()
    write_reports([Graded(check, Result(True, "ok", picture=b"new"))], str(staging))
    copy = tmp_path / "copy" / "r.json"
    move_reports(staging, copy, keep=True)
    assert all(p.exists() for p in report_files(staging) + report_files(copy))
    assert (pictures_folder(copy) / f"{lab}_{env_id}.png").read_bytes() == b"new"
