"""The learned player in the world: its commands, a short seeded learning run that raises the success
rate (the gating learns to avoid primitives whose strokes cannot be run), and a resumed run that ends
as an uninterrupted one."""

import csv
import dataclasses
import json

import numpy as np
import pytest

from tabletennis.cli import main
from tabletennis.evaluation.episode import Session
from tabletennis.evaluation.learning import (LearnConfig, Learner, attempt_rewards,
                                             trial_reward)
from tabletennis.primitives.demonstrations import library_from_demonstrations, save_demonstrations
from tabletennis.primitives.gating import GatingConfig
from tabletennis.primitives.library import LibraryEntry, save_library
from tabletennis.world.launcher import ServeMode
from tests.momp_support import chapter3, scripted_demonstrations


@pytest.fixture(scope="module")
def libraries(tmp_path_factory):
    """A library of scripted strokes, and the same with two wild primitives (their forcing 40 times
    too strong: no stroke of theirs stays inside the limits) at the fixed serve's augmented state,
    where they dominate the mixture."""
    folder = tmp_path_factory.mktemp("momp")
    demos = scripted_demonstrations(chapter3().with_seed(7), range(10))
    good = library_from_demonstrations(demos)
    save_demonstrations(folder / "demos.npz", demos)
    good_path = save_library(folder / "good.npz", good)
    scenario = fixed_scenario(good_path)
    session = Session(scenario, player="momp")
    session.run(0)
    s = session.player.stage_machine.trial_output.Eval(
        session.player.stage_machine.GetMyContextFromRoot(session.world.simulator.get_context()))
    wild = [LibraryEntry(e.primitive.replace(weights=40.0 * e.primitive.weights),
                         name=f"wild {k}", augmented_state=s.augmented + 0.001 * k)
            for k, e in enumerate(good[:2])]
    return folder, good_path, save_library(folder / "mixed.npz", good + wild)


def fixed_scenario(library, retry_stroke=False):
    """The fixed serve, and one net clearance for every draw (-0.53: with the lower two the IK puts
    the blade within 10 mm of the table for this serve, and the ball is refused before any
    primitive is asked), so that every trial is the same ball and only the learning changes. A
    refused stroke is let go (retry_stroke off) unless asked: a retry returns this ball before any
    learning (test_a_refused_mixture_is_learned_from_though_the_ball_is_tried_again)."""
    s = chapter3(library=str(library), retry_stroke=retry_stroke)
    strategy = dataclasses.replace(s.planner.strategy, net_heights=(-0.53,))
    return dataclasses.replace(s, launcher=dataclasses.replace(s.launcher, mode=ServeMode.FIXED),
                               planner=dataclasses.replace(s.planner, strategy=strategy))


def test_a_short_seeded_learning_run_raises_the_success_rate(libraries, tmp_path):
    _, _, mixed = libraries
    out = tmp_path / "learn"
    learner = Learner(fixed_scenario(mixed), out, LearnConfig(trials=21, eval_balls=2, window=3))
    s = learner.run()
    assert s["success_before"] == 0.0 and s["success_after"] == 1.0
    assert s["pruned"] >= 2 and s["pruned_mean_success"] == 0.0
    g = learner.state.gating
    assert g.pruned[-2:].all()   # the wild ones
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["trial"]) for r in rows] == list(range(21))
    assert rows[0]["success"] == "0" and rows[-1]["success"] == "1"
    rates = [float(r["running_success_rate"]) for r in rows]
    assert rates[0] == 0.0 and rates[-1] > 0.5 and rates == sorted(rates)
    assert int(rows[-1]["primitives_alive"]) == g.size - s["pruned"]
    assert (out / "learning_curve.png").stat().st_size > 1000
    summary = json.loads((out / "summary.json").read_text())
    for key in ("success_before", "success_after", "pruned_fraction", "pruned_mean_success",
                "trials"):
        assert key in summary
    assert (out / "learned_state.npz").is_file()


def test_a_refused_mixture_is_learned_from_though_the_ball_is_tried_again(libraries, tmp_path):
    # With MompConfig.retry_stroke the wild mixture's refused stroke is followed by a retry further
    # along the path, where the gating weighs the good primitives and the ball is returned. The
    # learner updates the gating once per attempt: the refused mixture with a miss's reward, the
    # returned one with its outcome; so the wild primitives are pruned as without the retry
    # (learning from the last attempt alone, they never were: every trial was a success).
    _, _, mixed = libraries
    learner = Learner(fixed_scenario(mixed, retry_stroke=True), tmp_path / "learn",
                      LearnConfig(trials=12, eval_balls=1, window=3))
    s = learner.run()
    rows = learner.rows
    assert s["success_before"] == 1.0 and all(r["success"] for r in rows)
    assert rows[0]["updates"] >= 2   # the refused attempt and the returned one
    assert learner.state.gating.pruned[-2:].all()
    assert rows[-1]["updates"] == 1   # the wild ones gone, the first attempt returns the ball


def test_the_outcome_goes_to_the_stroke_that_ran_and_a_miss_to_every_other_attempt():
    # A ball's attempts along its path: a refused mixture, a stroke that ran and missed, a refused
    # retry, the stroke that returned it, then a refusal on its way out (no hitting point).
    from tabletennis.planning.momp_meta import TrialRecord

    cfg = GatingConfig()
    w = np.ones(3)
    refused = TrialRecord(0, np.zeros(6), np.zeros(0), weights=w, reason="J6")
    ran = dataclasses.replace(refused, executed=True, reason="")
    records = (refused, ran, refused, ran, TrialRecord.refused(4, "no hitting point"))
    scored = attempt_rewards(records, 0.9, True, cfg)
    miss = np.exp(-cfg.miss_distance)
    assert [(r, ok) for _, r, ok in scored] == [(pytest.approx(miss), False)] * 3 + [
        (0.9, True), (pytest.approx(miss), False)]
    assert [x[0] for x in scored] == list(records)
    # Nothing ran: the outcome (a refusal's miss) is the last record's.
    assert [ok for *_, ok in attempt_rewards((refused,), 0.0, False, cfg)] == [False]
    assert attempt_rewards((refused,), 0.25, True, cfg)[0][1:] == (0.25, True)


def test_a_resumed_run_ends_as_an_uninterrupted_one(libraries, tmp_path):
    _, _, mixed = libraries
    scenario = fixed_scenario(mixed)
    whole = Learner(scenario, tmp_path / "whole", LearnConfig(trials=4, eval_balls=1, window=2))
    whole.run()
    first = Learner(scenario, tmp_path / "cut", LearnConfig(trials=2, eval_balls=1, window=2),
                    session=whole.session)
    first.run()
    rest = Learner(scenario, tmp_path / "cut", LearnConfig(trials=4, eval_balls=1, window=2),
                   session=whole.session)
    assert rest.state.trials == 2
    rest.run()
    read = lambda p: [json.loads(x) for x in (p / "trials.jsonl").read_text().splitlines()]  # noqa
    assert read(tmp_path / "cut") == read(tmp_path / "whole")
    np.testing.assert_array_equal(rest.state.gating.means, whole.state.gating.means)


def test_rewards_follow_the_thesis_distance_rule():
    cfg = GatingConfig()
    assert trial_reward({"landing": "opponent_court", "target_error_m": 0.2, "on_court": True},
                        cfg) == (pytest.approx(np.exp(-0.2)), 0.2, True)
    assert trial_reward({"landing": "out", "target_error_m": 1.0, "on_court": False},
                        cfg)[1] == 5.0   # missed the table: 5 m
    assert trial_reward({"result": "refused", "landing": None}, cfg)[0] == pytest.approx(np.exp(-5))


def test_the_commands_record_learn_and_evaluate(libraries, tmp_path, capsys):
    folder, good, _ = libraries
    demos = tmp_path / "demos.npz"
    assert main(["record-demos", "--balls", "3", "--player", "adaptive", "--out", str(demos),
                 "--scenario", "scenarios/thesis_chapter3.yaml", "--perception", "true"]) == 0
    assert demos.is_file() and (tmp_path / "demos_library.npz").is_file()
    out = tmp_path / "ev"
    assert main(["evaluate", "--player", "momp", "--library", str(good), "--balls", "1",
                 "--out", str(out), "--no-plots", "--scenario", "scenarios/thesis_chapter3.yaml",
                 "--perception", "true"]) == 0
    assert json.loads((out / "summary.json").read_text())["player"] == "momp"
    learn = tmp_path / "ln"
    assert main(["learn", "--library", str(folder / "demos.npz"), "--trials", "1",
                 "--eval-balls", "1", "--seed", "2", "--out", str(learn), "--window", "1",
                 "--scenario", "scenarios/thesis_chapter3.yaml", "--perception", "true"]) == 0
    assert json.loads((learn / "summary.json").read_text())["trials"] == 1


@pytest.mark.parametrize("argv, named", [
    (["evaluate", "--out", "x", "--player", "momp"], "--library"),
    (["evaluate", "--out", "x", "--player", "momp", "--library", "nope.npz"], "--library"),
    (["evaluate", "--out", "x", "--meta", "guess"], "--meta"),
    (["evaluate", "--out", "x", "--duration", "longest"], "--duration"),
    (["learn", "--out", "x", "--library", "nope.npz", "--trials", "2"], "--library"),
    (["learn", "--out", "x", "--trials", "0"], "--trials"),
    (["learn", "--trials", "3"], "--out"),
    (["record-demos", "--out", "x.npz"], "--balls"),
    (["record-demos", "--out", "x.npz", "--balls", "2", "--player", "momp"], "--player"),
])
def test_bad_arguments_of_the_learned_player_exit_2_naming_them(argv, named, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert named in capsys.readouterr().err


def test_the_momp_flags_reach_the_scenario():
    import argparse

    from tabletennis.cli_momp import apply_momp_flags, momp_flags
    from tabletennis.primitives.momp_config import StartPosture, StrokeDuration
    from tabletennis.scenario import Scenario

    p = argparse.ArgumentParser()
    momp_flags(p, str)
    args = p.parse_args(["--duration", "mixture", "--start", "relative"])
    s = apply_momp_flags(args, Scenario(), p)
    assert s.momp.duration is StrokeDuration.MIXTURE and s.momp.start is StartPosture.RELATIVE
    assert Scenario().momp.duration is StrokeDuration.FEASIBLE   # the default: limits kept
