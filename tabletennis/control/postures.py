"""Named arm postures (joint angles [rad], Barrett's convention, wam.md section 4.2).

READY: the arm waits with the racket in front of the robot, behind the table's robot-side end line,
about 0.35 m above the playing surface, blade facing the opponent. Found with InverseKinematics
(racket centre at (0.18, -0.07, -0.53) m in W, normal towards -y, joint limits shrunk by 0.35 rad):
with the table 0.30 m from the base (frames.py) the MPI lab's ready postures (wam.md 4.2) put the
racket into the table. The stroke library of the planner will bring its own postures.
"""

import numpy as np

READY = np.array([-0.45, -0.33, -0.48, 2.18, -3.24, -1.25, -0.49])
