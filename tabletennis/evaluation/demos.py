"""Recording demonstrations from the analytical players' own returning strokes (thesis Section 3.3.3:
"300 movement templates sampled from successful strokes of the analytical robot table tennis player").

    demos = record_demonstrations(scenario, balls=1000, player="biomimetic", work=Path("out/demos"))

A batch of serves is played (evaluation/batch.py: resumable, K workers, the arm's and ball's
trajectories saved per serve, `work/serves.jsonl` and `work/trajectories/`). Every serve the player
returned to the opponent's court while the arm stayed within its limits (the row's largest joint
speed and torque over their limits at most 1) becomes a demonstration, read from the recording as a
real arm's would be: the plant's joint positions and velocities at every step, the ball-racket contact
where the ball, moving towards the robot (+y), turns away from it (the last sample before that is the
contact sample), the submovements by contact, zero velocity and change of direction (primitives/
segmentation.py, speeds scaled by the joints' limits), and the augmented state: the ball's position and
velocity at the contact and the hitting submovement's duration (primitives/demonstrations.py). Its reward is exp(-the return's distance from its target).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from tabletennis.errors import DmpError
from tabletennis.evaluation.batch import TRAJECTORIES, run_batch
from tabletennis.primitives.demonstrations import Demonstration, demonstration_from_recording
from tabletennis.primitives.segmentation import HITTING
from tabletennis.scenario import Scenario
from tabletennis.world.models import add_arm_only, arm_limits


def racket_contact(ball_v: np.ndarray) -> int | None:
    """The last sample before the ball, moving towards the robot (v_y > 0), turns away (v_y < 0);
    None if it never does."""
    vy = np.asarray(ball_v, dtype=float)[:, 1]
    turns = np.flatnonzero((vy[:-1] > 0.0) & (vy[1:] < 0.0))
    return int(turns[0]) if turns.size else None


def demonstration_from_serve(arrays: dict, row: dict, *, source: str, speed_scale) -> Demonstration:
    """The demonstration of one recorded serve (module docstring); DmpError if it holds no stroke
    with a hitting submovement."""
    t, q, qd = arrays["t"], arrays["q"], arrays["v"]
    k = racket_contact(arrays["ball_v"])
    if k is None:
        raise DmpError(f"serve {row['index']}: the ball never turns away from the robot")
    s = np.concatenate([arrays["ball_p"][k], arrays["ball_v"][k]])
    distance = row.get("target_error_m")
    reward = math.exp(-distance) if distance is not None else math.nan
    demo = demonstration_from_recording(t, q, qd, t_contact=float(t[k]), ball_state=s,
                                        source=source, reward=reward, speed_scale=speed_scale)
    demo.submovement(HITTING)   # raises if the contact ends no submovement
    return demo


def returned_within_limits(row: dict) -> bool:
    return (row.get("result") == "hit" and bool(row.get("on_court"))
            and row.get("max_joint_speed_ratio", math.inf) <= 1.0
            and row.get("max_joint_torque_ratio", math.inf) <= 1.0 + 1e-9)


def record_demonstrations(scenario: Scenario, *, balls: int, work: Path, player: str = "biomimetic",
                          workers: int = 1, limit: int | None = None,
                          progress=None) -> tuple[list[Demonstration], list[dict]]:
    """Plays serves 0 .. balls - 1 with `player` (batch in `work`, resumed if there) and returns the
    demonstrations of its returns (at most `limit`, in serve order) and all the rows."""
    rows = run_batch(scenario, balls=balls, workers=workers, out=Path(work), player=player,
                     save_trajectories=True, progress=progress)
    plant = MultibodyPlant(time_step=0.0)
    arm = add_arm_only(plant, scenario.world.scene)
    plant.Finalize()
    speed_scale = arm_limits(plant, arm.wam).v_max
    demos = []
    for row in rows:
        if not returned_within_limits(row):
            continue
        path = Path(work) / TRAJECTORIES / f"serve_{row['index']:04d}.npz"
        with np.load(path, allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        try:
            demos.append(demonstration_from_serve(arrays, row, source=player,
                                                  speed_scale=speed_scale))
        except DmpError:
            continue   # a return without a clean hitting submovement (reported by the counts)
        if limit is not None and len(demos) >= limit:
            break
    return demos, rows
