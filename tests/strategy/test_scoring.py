import pytest

from tabletennis.strategy.scoring import (OPPONENT, PLAYER, Scoreboard, ScoringError, Verdict,
                                          judge_return)

Y_NET = -1.67


def play(board, winners):
    servers = []
    for w in winners:
        servers.append(board.server())
        board.award(w)
    return servers


def test_service_changes_every_two_points_then_every_point_from_ten_all():
    b = Scoreboard()
    servers = play(b, [PLAYER, OPPONENT] * 10)          # 10:10
    assert servers == [0, 0, 1, 1] * 5
    assert b.points == [10, 10] and b.sets == [0, 0]
    servers = play(b, [PLAYER, OPPONENT, PLAYER, PLAYER])   # 11:10, 11:11, 12:11, 13:11
    assert servers == [0, 1, 0, 1]
    assert b.sets == [1, 0] and b.set_scores == [(13, 11)] and b.points == [0, 0]


def test_set_needs_eleven_and_a_two_point_lead():
    b = Scoreboard()
    play(b, [PLAYER] * 10 + [OPPONENT] * 9)
    assert b.sets == [0, 0]
    b.award(PLAYER)                                   # 11:9
    assert b.set_scores == [(11, 9)] and b.sets == [1, 0]


def test_receiver_of_the_first_set_serves_first_in_the_next_and_best_of_five():
    b = Scoreboard(first_server=PLAYER)
    play(b, [OPPONENT] * 11)
    assert b.sets == [0, 1] and b.server() == OPPONENT
    play(b, [OPPONENT] * 11)
    assert b.server() == PLAYER
    play(b, [PLAYER] * 11 + [PLAYER] * 11)
    assert not b.over and b.sets == [2, 2]
    play(b, [OPPONENT] * 11)
    assert b.over and b.winner == OPPONENT and b.totals == [22, 33]
    with pytest.raises(ScoringError, match="over"):
        b.award(PLAYER)
    with pytest.raises(ScoringError, match="winner"):
        Scoreboard().award(2)


def test_judging_a_struck_ball():
    # a near striker's ball: good on the far half, let on a serve that touched the net first
    assert judge_return(["table"], [-2.5], y_net=Y_NET, striker_near=True, serve=False) \
        is Verdict.GOOD
    assert judge_return(["net", "table"], [Y_NET, -1.8], y_net=Y_NET, striker_near=True,
                        serve=False) is Verdict.GOOD
    assert judge_return(["net", "table"], [Y_NET, -1.8], y_net=Y_NET, striker_near=True,
                        serve=True) is Verdict.LET
    # own half, the floor, the net alone, no impact at all: the striker's fault
    for surfaces, ys in ((["net", "table"], [Y_NET, -1.5]), (["floor"], [-3.5]), (["net"], [Y_NET]),
                         ([], [])):
        assert judge_return(surfaces, ys, y_net=Y_NET, striker_near=True, serve=False) \
            is Verdict.FAULT
    # the far striker's good ball lands on the near half
    assert judge_return(["table"], [-1.0], y_net=Y_NET, striker_near=False, serve=True) \
        is Verdict.GOOD
    assert judge_return(["table"], [-2.0], y_net=Y_NET, striker_near=False, serve=False) \
        is Verdict.FAULT
