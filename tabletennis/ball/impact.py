"""Impact laws of the ball against a surface (table, net, floor) or a moving racket. Pure numpy.

All functions take the ball's velocity v and angular velocity w just before the impact (shape (3,),
world frame), the unit contact normal n pointing from the surface towards the ball's centre, and return
(v', w') just after it.

Two laws (`ImpactLaw`):
  * THESIS (section 2.3.2): v_n' = -e_n v_n, v_t' = e_t v_t, spin untouched. For the table this is
    x' = eps_T x with eps_T = [e_Tx, e_Ty, -e_Tz]. For the racket (section 2.3.3, Eq. 2.3) it acts on
    the velocity relative to the racket: o_par - v = e_R (-i_par + v), tangential relative kept.
  * RIGID_SPHERE: restitution along n and a Coulomb friction impulse at the contact point, capped
    where the contact point stops slipping (the ball then rolls), with the resulting spin change. For a
    ball of inertia alpha m r^2 hitting with contact-point slip u_t the tangential impulse is
    J_t = -min(mu J_n, m alpha / (1 + alpha) |u_t|) u_t / |u_t|.
"""

from __future__ import annotations

import numpy as np

from tabletennis.ball.params import BallParams, ImpactLaw, SurfaceCoefficients


def surface_impact(v: np.ndarray, w: np.ndarray, n: np.ndarray, coeffs: SurfaceCoefficients,
                   law: ImpactLaw, ball: BallParams,
                   v_surface: np.ndarray | None = None,
                   mass_ratio: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Post-impact (v', w') of a ball meeting a surface with unit normal n.

    v_surface: velocity of the surface's material point at the contact (racket); zero if None.
    mass_ratio: m_ball / m_surface_effective along n (0 for an immovable surface). A finite surface
        mass shares the normal impulse: the ball's velocity change is scaled by 1 / (1 + mass_ratio).
    """
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    n = np.asarray(n, dtype=float)
    v_s = np.zeros(3) if v_surface is None else np.asarray(v_surface, dtype=float)
    v_rel = v - v_s
    vn = float(v_rel @ n)
    if vn >= 0.0:  # separating already: no impulse
        return v.copy(), w.copy()
    e = coeffs.normal_restitution
    share = 1.0 / (1.0 + mass_ratio)
    v_rel_t = v_rel - vn * n
    if law is ImpactLaw.THESIS:
        dv = share * (-(1.0 + e) * vn * n + (coeffs.tangential_factor - 1.0) * v_rel_t)
        return v + dv, w.copy()
    # Rigid sphere with Coulomb friction (per unit ball mass).
    r = ball.radius
    alpha = ball.inertia_ratio
    jn = -(1.0 + e) * vn * share                 # normal impulse / m  (> 0)
    u = v_rel_t - r * np.cross(w, n)             # slip of the contact point (p - r n)
    u_t = u - (u @ n) * n
    slip = float(np.linalg.norm(u_t))
    if slip > 1e-12:
        jt_mag = min(coeffs.friction * jn, share * alpha / (1.0 + alpha) * slip)
        jt = -jt_mag * u_t / slip
    else:
        jt = np.zeros(3)
    v_new = v + jn * n + jt
    # dw = (-r n) x J_t / (alpha m r^2)
    w_new = w + np.cross(-r * n, jt) / (alpha * r * r)
    return v_new, w_new


def table_bounce(v: np.ndarray, w: np.ndarray, coeffs: SurfaceCoefficients, law: ImpactLaw,
                 ball: BallParams) -> tuple[np.ndarray, np.ndarray]:
    """Bounce on a horizontal surface (normal +z)."""
    return surface_impact(v, w, np.array([0.0, 0.0, 1.0]), coeffs, law, ball)


def racket_speed_for_rebound(i: np.ndarray, o: np.ndarray, n: np.ndarray, e_R: float) -> float:
    """Racket speed v along its normal n that turns incoming i into outgoing o (Eq. 2.3).

    From o_par - v = e_R (-i_par + v): v = (o_par + e_R i_par) / (1 + e_R).
    """
    n = np.asarray(n, dtype=float)
    return float((o @ n + e_R * (i @ n)) / (1.0 + e_R))
