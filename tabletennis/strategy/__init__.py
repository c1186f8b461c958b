"""Table tennis strategy as an MDP and its reward learned by model-free IRL (thesis chapter 4).

ballistics.py  the only door into tabletennis.ball: a lookup of BallModel master flights for planning
               many candidate returns at once, and fly_stroke for the executed flight
features.py    the reward features of thesis 4.2.3 (pure numpy)
data.py        the rally data model: one row per stroke, CSV / Parquet with a checked schema
scoring.py     ITTF scoring and the verdict on a struck ball
players.py     simulated players: a reward they choose by (softmax), skill, the thesis 4.3.1 roster
matches.py     the match simulator and the simulated study
irl.py         MMG (Algorithm 6), MMS (Algorithm 7), RE (Algorithm 8)
evaluation.py  thesis 4.3.2's leave-one-subject-out evaluation and the recovery of a planted reward
learned.py     IrlStrategy: the robot's target and net height maximising a learned reward; reward files
__main__.py    python -m tabletennis.strategy simulate / learn
"""
