"""Where each impact mode holds the thesis's coefficients: restitution against impact speed.

For the table (vertical drops, and oblique bounces at 35-60 degrees from the surface) and for the
racket (normal hits on the held blade), the coefficients the world's own impact records show, in both
modes, beside the thesis's e_Tz = 0.92, e_T(x,y) = 0.73, e_R = 0.78 (section 2.4.1).

    python benchmarks/contact_coefficients.py [--quick]

Last line JSON: {"compliant": {"table_e_at_2.4": ..., "racket_e_at_3": ..., "racket_e": {speed: e},
"table_e": {speed: e}, "tangential": {angle: ratio}}, "event": {...}, "compliant_racket_holds_up_to":
speed}.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

from tabletennis.evaluation.calibration import racket_restitution, table_bounce
from tabletennis.scenario import add_scenario_argument, scenario_or_default
from tabletennis.world.config import ImpactMode, WorldConfig


def run(*, quick: bool = False, world: WorldConfig | None = None) -> dict:
    """world: the scenario's world (its impact mode is set per measurement)."""
    base = world or WorldConfig()
    racket_speeds = (1.5, 3.0, 5.0, 8.0) if quick else (1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0)
    drop_speeds = (1.0, 2.4, 4.0) if quick else (1.0, 1.5, 2.4, 3.0, 4.0, 5.0)
    angles = (35, 50) if quick else (30, 35, 40, 50, 60)
    out = {}
    for mode in (ImpactMode.COMPLIANT, ImpactMode.EVENT):
        cfg = dataclasses.replace(base, mode=mode)
        racket = {s: racket_restitution(cfg, s).normal for s in racket_speeds}
        table = {s: table_bounce(cfg, [0.0, 0.0, -s]).normal for s in drop_speeds}
        tangential = {}
        for a in angles:
            speed = 5.0
            v = [0.0, speed * math.cos(math.radians(a)), -speed * math.sin(math.radians(a))]
            tangential[a] = table_bounce(cfg, v).tangential
        print(f"{mode.value}:")
        print("  racket e_R  " + "  ".join(f"{s:g} m/s: {e:.3f}" for s, e in racket.items())
              + "   (thesis 0.78)")
        print("  table e_Tz  " + "  ".join(f"{s:g} m/s: {e:.3f}" for s, e in table.items())
              + "   (thesis 0.92)")
        print("  table e_T   " + "  ".join(f"{a} deg: {r:.3f}" for a, r in tangential.items())
              + "   (thesis 0.73, 5 m/s)", flush=True)
        out[mode.value] = {"racket_e": {str(s): round(e, 4) for s, e in racket.items()},
                           "table_e": {str(s): round(e, 4) for s, e in table.items()},
                           "tangential": {str(a): round(r, 4) for a, r in tangential.items()},
                           "table_e_at_2.4": round(table[2.4], 4),
                           "racket_e_at_3": round(racket[3.0], 4)}
    holds = [s for s, e in zip(racket_speeds, out["compliant"]["racket_e"].values())
             if abs(e - 0.78) <= 0.03]
    out["compliant_racket_holds_up_to"] = max(holds) if holds else None
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a run of well under a minute")
    add_scenario_argument(parser)
    args = parser.parse_args()
    print(json.dumps(run(quick=args.quick, world=scenario_or_default(args.scenario).world)))


if __name__ == "__main__":
    main()
