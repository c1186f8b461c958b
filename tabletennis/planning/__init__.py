"""The biomimetic planner (thesis section 2.3, Algorithm 1, Appendix A).

hitting_point.py   outgoing velocity o, racket normal n_rd and speed (pure; the reference ball model)
strategy.py        where to return the ball: target and net height, uniform over configurable sets
ik.py              the comfort-posture IK program (pydrake InverseKinematics + SNOPT), joint velocities
quintic.py         fifth-order boundary polynomials and the acceleration-minimising final acceleration
strokes.py         the stroke library: two forehands and a backhand, chosen by hitting-plane region
planner.py         HitPlanner: target -> hit solve -> stroke -> IK, a PlannedHit or a Refusal
stage_machine.py   StageMachine LeafSystem: awaiting / preparation / hitting / finishing
oracle.py          OraclePredictor LeafSystem: reference-model crossings on the predictor's ports
"""
