"""Symbolic proof of the numerical core and of our reading of the paper (issue 2, "sympy test").

The rigid-body chain body -> rocker -> bogie -> wheel -> contact is built here in sympy straight from
``docs/conventions.md`` (§3 rotations, §4 link angular velocities, §5 lever arms, §7 contact frame, §8
no-slip relation), independently of ``trctl.core.kinematics``. It is then

1. compared with the numeric rows of ``trctl.core.kinematics.rows`` and the public
   ``trctl.wheel_rates_for_velocity`` / ``contact_angles_for_velocity`` at random points (relative 1e-12);
2. compared *exactly* with the paper's Appendix B (wheel rates), Appendix C (z-row coefficients, eq 79)
   and eqs 70-75 (zeta^y), transcribed verbatim in ``tests/_appendix_b.py`` and repaired there; every
   repair is shown to be necessary (the printed text is unreadable or wrong) and sufficient;
3. used to check the errata's evidence for reading eqs 1-7 as transposes and eqs 58-63 with the
   opposite sign, and to prove that step (1)'s straight-driving determinant is exactly cos(psi_i).

Exact identities are decided by a normal form, not by ``simplify``: after ``expand_trig`` every
expression is a polynomial in sin(v), cos(v) of single symbols, and reducing it modulo
sin(v)^2 + cos(v)^2 - 1 (one variable at a time; these generators form a Groebner basis) gives zero iff
the expression is identically zero.

Findings beyond ``shared/notes/paper-errata.md`` (see ``_appendix_b.REPAIRS``): B1 has the same
unclosed numerator parenthesis as theta_dot_2, and B4/B5 each need two closing parentheses (the factor
in front of ``(xdot + ...)`` and the numerator); with those, Appendices B and C match the chain exactly.
"""

from __future__ import annotations

import tokenize
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from _appendix_b import PRINTED, REPAIRS, repaired, to_sympy

import trctl
from trctl.core import kinematics as kin

PRESETS = ("curiosity", "perseverance", "osr")
WHEELS = (1, 2, 3, 4, 5, 6)  # paper numbering; array column i - 1 (conventions §2)
SEEDS = (0, 1, 2)
N = 64  # samples per random batch
RTOL = 1e-12

GEOM = ("l_fd", "kappa1", "l_db", "kappa2", "l_bm", "kappa3", "l_br", "kappa4")
GEOM += ("R_w", "Y_of", "Y_om", "Y_or", "X_od", "Z_od")
STATE = ("omega_x", "omega_y", "beta", "beta_dot", "rho1", "rho2", "rho1_dot", "rho2_dot")
UNKNOWN = ("xdot", "ydot", "zdot", "omega_z")
PER_WHEEL = tuple(f"{n}{i}" for i in WHEELS for n in ("eta", "psi"))
ARGS = GEOM + STATE + UNKNOWN + PER_WHEEL
S = {n: sp.Symbol(n, real=True) for n in ARGS}
ZERO_UNKNOWNS = {S[n]: 0 for n in UNKNOWN}
SEED_TEXT = "shared/seed/000_5bbdfa4ffe17019e.txt"


# ---------------------------------------------------------------------------------------------- chain
def Ry(a: sp.Expr) -> sp.Matrix:
    """conventions §3 (active; with z down R_y(+a) lifts the +x end)."""
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def Rz(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


@dataclass(frozen=True)
class WheelChain:
    """One wheel's velocity of its centre A_i in the contact frame (``V``) and in the wheel frame
    (``v_wheel``), and its link's angular velocity in the contact frame (``zeta``, eqs 64-69)."""

    V: sp.Matrix
    v_wheel: sp.Matrix
    zeta: sp.Matrix

    @property
    def x_row(self) -> sp.Expr:
        """R_w theta_dot_i = V^x + R_w zeta^y (conventions §8, eqs 58-63 repaired)."""
        return sp.expand(self.V[0] + S["R_w"] * self.zeta[1])

    @property
    def z_row(self) -> sp.Expr:
        """The contact-frame z velocity, 0 by the definition of eta (eq 78)."""
        return sp.expand(self.V[2])


@cache
def derive(i: int, literal: bool = False) -> WheelChain:
    """Wheel i (1..6) down eqs 42-57. ``literal`` reads every rotation of eqs 1-7 as printed, i.e. the
    transpose of conventions §3 (the reading the errata rejects)."""
    T = (lambda m: m.T) if literal else (lambda m: m)
    side = 1 if i % 2 else -1  # +1 left (rk1, bg1), -1 right (rk2, bg2): conventions §3
    e_y = sp.Matrix([0, 1, 0])
    v_O = sp.Matrix([S["xdot"], S["ydot"], S["zdot"]])  # eq 42 with ydot kept
    omega = sp.Matrix([S["omega_x"], S["omega_y"], S["omega_z"]])
    OD = sp.Matrix([S["X_od"], 0, S["Z_od"]])  # §5
    bd_R_rk = T(Ry(side * S["beta"]))
    w_rk = omega + side * S["beta_dot"] * e_y  # §4
    if i <= 2:
        DA = bd_R_rk * sp.Matrix(
            [S["l_fd"] * sp.cos(S["kappa1"]), -side * S["Y_of"], S["l_fd"] * sp.sin(S["kappa1"])]
        )
        V_A = v_O + omega.cross(OD) + w_rk.cross(DA)  # eqs 43-45 (A D = -D A)
        bd_R_link, w_link = bd_R_rk, w_rk
    else:
        rho, rho_dot = (S["rho1"], S["rho1_dot"]) if side > 0 else (S["rho2"], S["rho2_dot"])
        DB = bd_R_rk * sp.Matrix([-S["l_db"] * sp.cos(S["kappa2"]), 0, S["l_db"] * sp.sin(S["kappa2"])])
        bd_R_bg = bd_R_rk * T(Ry(rho))  # rk_R_bg = R_y(rho): bd_R_bg = R_y(side beta + rho)
        w_bg = w_rk + rho_dot * e_y
        if i <= 4:
            BA = sp.Matrix(
                [S["l_bm"] * sp.cos(S["kappa3"]), -side * S["Y_om"], S["l_bm"] * sp.sin(S["kappa3"])]
            )
        else:
            BA = sp.Matrix(
                [-S["l_br"] * sp.cos(S["kappa4"]), -side * S["Y_or"], S["l_br"] * sp.sin(S["kappa4"])]
            )
        V_A = v_O + omega.cross(OD) + w_rk.cross(DB) + w_bg.cross(bd_R_bg * BA)  # eqs 46-51
        bd_R_link, w_link = bd_R_bg, w_bg
    bd_R_w = bd_R_link * T(Rz(S[f"psi{i}"]))
    bd_R_eta = bd_R_w * T(Ry(S[f"eta{i}"]))
    return WheelChain(V=bd_R_eta.T * V_A, v_wheel=bd_R_w.T * V_A, zeta=bd_R_eta.T * w_link)


def coefficients(row: sp.Expr) -> tuple[sp.Expr, ...]:
    """(d/dxdot, d/dydot, d/dzdot, d/domega_z, constant) of a row linear in the unknowns."""
    return (*(sp.diff(row, S[n]) for n in UNKNOWN), row.xreplace(ZERO_UNKNOWNS))


def middle_unsteered(i: int, e: sp.Expr) -> sp.Expr:
    """Appendix B2/B3, C9-C16 and eqs 72-73 assume psi3 = psi4 = 0 (middle wheels do not steer)."""
    return e.subs(S[f"psi{i}"], 0) if i in (3, 4) else e


# -------------------------------------------------------------------------------- exact identities
def trig_normal_form(e: sp.Expr) -> sp.Expr:
    """Normal form of a trigonometric polynomial modulo sin^2 + cos^2 = 1 (see module docstring)."""
    e = sp.expand(sp.expand_trig(sp.expand(e)))
    subs, pairs = {}, set()
    for f in e.atoms(sp.sin, sp.cos):
        (v,) = f.args
        if not v.is_Symbol:
            raise ValueError(f"expand_trig left a compound argument: {f}")
        s_v, c_v = sp.Symbol(f"sin_{v}"), sp.Symbol(f"cos_{v}")
        subs[sp.sin(v)], subs[sp.cos(v)] = s_v, c_v
        pairs.add((s_v, c_v))
    e = sp.expand(e.xreplace(subs))
    for s_v, c_v in sorted(pairs, key=str):
        e = sp.rem(e, s_v**2 + c_v**2 - 1, s_v)
    return sp.expand(e)


def identical(a: sp.Expr, b: sp.Expr) -> bool:
    return trig_normal_form(a - b) == 0


# ---------------------------------------------------------------------------------- numeric points
def random_point(rng: np.random.Generator, n: int = N) -> dict[str, np.ndarray]:
    """Nonzero suspension, steering (all wheels), contact angles, attitude and body rates, within the
    core's input limits (|beta|, |rho| <= 45 deg, |psi| < 90 deg)."""
    u = lambda lim: rng.uniform(-lim, lim, n)  # noqa: E731
    p = {"omega_x": u(0.3), "omega_y": u(0.3), "omega_z": u(0.3), "beta": u(0.5), "beta_dot": u(0.3)}
    p |= {"rho1": u(0.6), "rho2": u(0.6), "rho1_dot": u(0.3), "rho2_dot": u(0.3)}
    p |= {"xdot": u(0.5), "ydot": u(0.2), "zdot": u(0.2)}
    for i in WHEELS:
        p[f"eta{i}"], p[f"psi{i}"] = u(1.2), u(1.2)
    return p


def geom_values(g: trctl.RoverGeometry) -> dict[str, float]:
    return {n: getattr(g, n) for n in GEOM}


@cache
def numeric(exprs: tuple[sp.Expr, ...]):
    """lambdify once per expression tuple; returns f(values: dict) -> list of arrays."""
    f = sp.lambdify([S[n] for n in ARGS], list(exprs), "numpy")

    def call(values: dict[str, np.ndarray | float]) -> list[np.ndarray]:
        shape = np.broadcast(*values.values()).shape
        return [np.broadcast_to(np.asarray(r, dtype=float), shape) for r in f(*(values[n] for n in ARGS))]

    return call


def per_wheel(p: dict[str, np.ndarray], stem: str) -> np.ndarray:
    return np.stack([p[f"{stem}{i}"] for i in WHEELS], axis=1)


def assert_close(actual: np.ndarray, expected: np.ndarray, what: str) -> None:
    scale = max(1.0, float(np.abs(expected).max()))
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * scale, err_msg=what)


# ===================================================================== 1. chain vs the numeric core
@pytest.fixture(scope="module")
def row_functions():
    """Per wheel: lambdified (P, Y, Q, S, q) of the x-row and (a1, ay, a2, a3, c) of the z-row."""
    return {i: numeric((*coefficients(derive(i).x_row), *coefficients(derive(i).z_row))) for i in WHEELS}


ROW_FIELDS = ("P", "Y", "Q", "S", "q", "a1", "ay", "a2", "a3", "c")


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("preset", PRESETS)
def test_symbolic_rows_equal_kinematics_rows(row_functions, preset, seed):
    """Every coefficient of every wheel's x-row and z-row, in the internal (paper) frame; the OSR
    geometry is stored internally, so internal quantities are fed to it directly."""
    g = trctl.RoverGeometry.preset(preset)
    p = random_point(np.random.default_rng(seed))
    rho = np.stack([p["rho1"], p["rho2"]], axis=1)
    rho_dot = np.stack([p["rho1_dot"], p["rho2_dot"]], axis=1)
    ch = kin.chain(g, p["beta"], rho)
    m = kin.known_motion(ch, p["omega_x"], p["omega_y"], p["beta_dot"], rho_dot)
    rows = kin.rows(g, ch, m, per_wheel(p, "psi"), per_wheel(p, "eta"))
    values = geom_values(g) | p
    for i in WHEELS:
        for name, sym in zip(ROW_FIELDS, row_functions[i](values), strict=True):
            assert_close(getattr(rows, name)[:, i - 1], sym, f"{preset} wheel {i} row field {name}")


def to_user_frame(g: trctl.RoverGeometry, p: dict[str, np.ndarray]):
    """(state, eta, v_body) in the user's frame, and the map of internal per-wheel results to user ones,
    written out from conventions §9 (independent of ``trctl.core.frames``)."""
    omega = np.stack([p["omega_x"], p["omega_y"], p["omega_z"]], axis=1)
    rho = np.stack([p["rho1"], p["rho2"]], axis=1)
    rho_dot = np.stack([p["rho1_dot"], p["rho2_dot"]], axis=1)
    v = np.stack([p["xdot"], p["ydot"], p["zdot"]], axis=1)
    psi, eta = per_wheel(p, "psi"), per_wheel(p, "eta")
    if not g.reversed:
        state = trctl.RoverState(
            omega=omega, beta=p["beta"], beta_dot=p["beta_dot"], rho=rho, rho_dot=rho_dot, psi=psi
        )
        return state, eta, v, lambda a, odd: a
    flip = np.array([-1.0, -1.0, 1.0])
    user_of_paper = [5, 4, 3, 2, 1, 0]  # user (LF, RF, LM, RM, LR, RR) = paper wheels (6, 5, 4, 3, 2, 1)
    state = trctl.RoverState(
        omega=omega * flip,
        beta=p["beta"],
        beta_dot=p["beta_dot"],
        rho=-rho[:, ::-1],
        rho_dot=-rho_dot[:, ::-1],
        psi=psi[:, user_of_paper],
    )
    return state, -eta[:, user_of_paper], v * flip, lambda a, odd: (-1 if odd else 1) * a[:, user_of_paper]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("preset", PRESETS)
def test_symbolic_theta_dot_equals_wheel_rates_for_velocity(preset, seed):
    g = trctl.RoverGeometry.preset(preset)
    p = random_point(np.random.default_rng(100 + seed))
    f = numeric(tuple(derive(i).x_row / S["R_w"] for i in WHEELS))
    expected = np.stack(f(geom_values(g) | p), axis=1)
    state, eta, v, out = to_user_frame(g, p)
    w = trctl.wheel_rates_for_velocity(g, state, eta, v)
    assert not w.failed.any()
    assert_close(w.theta_dot, out(expected, True), f"{preset}: theta_dot (user frame)")


@pytest.mark.parametrize("preset", PRESETS)
def test_core_contact_angle_is_eq40_of_symbolic_wheel_velocity_and_zeroes_z_row(preset):
    """contact_angles_for_velocity = -arctan(v_z / v_x) of the symbolic wheel-frame velocity (eq 40),
    and at that angle the symbolic contact-frame z velocity vanishes (eq 78)."""
    g = trctl.RoverGeometry.preset(preset)
    p = random_point(np.random.default_rng(7))
    values = geom_values(g) | p
    vel = numeric(tuple(e for i in WHEELS for e in (derive(i).v_wheel[0], derive(i).v_wheel[2])))(values)
    eta = -np.arctan(np.stack(vel[1::2], axis=1) / np.stack(vel[0::2], axis=1))
    state, _, v, out = to_user_frame(g, p)
    ca = trctl.contact_angles_for_velocity(g, state, v)
    assert not ca.failed.any()
    assert_close(ca.eta, out(eta, True), f"{preset}: eta (user frame)")
    values |= {f"eta{i}": eta[:, i - 1] for i in WHEELS}
    vz = np.stack(numeric(tuple(derive(i).z_row for i in WHEELS))(values), axis=1)
    speed = max(1.0, float(np.abs(np.stack(vel[0::2], axis=1)).max()))
    assert np.abs(vz).max() <= RTOL * speed


# ======================================================================= 2. the paper's appendices
C_KEYS = tuple(k for i in WHEELS for k in (f"a_{i}1", f"a_{i}2", f"a_{i}3", f"b_{i}"))


def chain_appendix_c(key: str) -> sp.Expr:
    """eq 79, a_i1 xdot + a_i2 zdot + a_i3 omega_z = b_i, from the chain's z-row with ydot = 0 (eq 41)."""
    i = int(key[2])
    dx, _, dz, dw, const = coefficients(derive(i).z_row)
    e = {"1": dx, "2": dz, "3": dw}[key[3]] if key[0] == "a" else -const
    return middle_unsteered(i, e)


def chain_appendix_b(i: int) -> sp.Expr:
    return middle_unsteered(i, derive(i).x_row.subs(S["ydot"], 0) / S["R_w"])


def chain_zeta_y(i: int) -> sp.Expr:
    return middle_unsteered(i, sp.expand(derive(i).zeta[1]))


def chain_expr(key: str) -> sp.Expr:
    if key.startswith("theta_dot_"):
        return chain_appendix_b(int(key[-1]))
    if key.startswith("zeta_y_"):
        return chain_zeta_y(int(key[-1]))
    return chain_appendix_c(key)


@pytest.mark.parametrize("key", C_KEYS)
def test_appendix_c_matches_chain_z_row(key):
    """C1-C24 (C19 repaired) are exactly the z-row of the chain: the paper's a_ij, b_i = -c_i."""
    assert identical(to_sympy(repaired(key), S), chain_expr(key))


@pytest.mark.parametrize("i", WHEELS)
def test_appendix_b_repaired_matches_chain_x_row(i):
    """B1, the unlabelled theta_dot_2 and B2-B5 (parentheses repaired) are exactly
    (V^x + R_w zeta^y) / R_w of the chain with ydot = 0: the conventions §8 sign."""
    assert identical(to_sympy(repaired(f"theta_dot_{i}"), S), chain_expr(f"theta_dot_{i}"))


@pytest.mark.parametrize("i", WHEELS)
def test_eqs_70_to_75_repaired_match_chain_zeta_y(i):
    assert identical(to_sympy(repaired(f"zeta_y_{i}"), S), chain_expr(f"zeta_y_{i}"))


@pytest.mark.parametrize("key", sorted(REPAIRS))
def test_every_repair_is_needed(key):
    """The printed equation is unreadable (unbalanced parentheses) or differs from the chain."""
    try:
        printed = to_sympy(PRINTED[key], S)
    except tokenize.TokenError:
        assert PRINTED[key].count("(") != PRINTED[key].count(")")
        return
    assert not identical(printed, chain_expr(key))


@pytest.mark.parametrize("key", sorted(set(PRINTED) - set(REPAIRS)))
def test_unrepaired_equations_are_used_as_printed(key):
    """Guard: what REPAIRS does not touch is printed right (B2, B3, all of Appendix C but C19)."""
    assert repaired(key) == PRINTED[key]
    assert identical(to_sympy(PRINTED[key], S), chain_expr(key))


# Other ways to balance the parentheses; none matches, so the repairs in _appendix_b are the readings.
ALTERNATIVE_READINGS = {
    "theta_dot_1 only the last term over R_w": ("theta_dot_1", [("))/R_w.", "))/R_w).")]),
    "theta_dot_2 only the last term over R_w": ("theta_dot_2", [("))/R_w.", "))/R_w).")]),
    "B4 factor closed after (xdot + ...)": (
        "theta_dot_5",
        [
            (r"\sin(\beta + \kappa_2)) + \cos(\eta_5)", r"\sin(\beta + \kappa_2))) + \cos(\eta_5)"),
            ("))/R_w.", ")))/R_w."),
        ],
    ),
    "B4 minus on the first product only": (
        "theta_dot_5",
        [
            (r"-((\cos(\beta)", r"(-(\cos(\beta)"),
            (r"\sin(\rho_1))(\dot{x}", r"\sin(\rho_1)))(\dot{x}"),
            ("))/R_w.", ")))/R_w."),
        ],
    ),
    "B5 factor closed after (xdot + ...)": (
        "theta_dot_6",
        [
            (r"\sin(\beta - \kappa_2)) - \cos(\eta_6)", r"\sin(\beta - \kappa_2))) - \cos(\eta_6)"),
            ("))/R_w.", ")))/R_w."),
        ],
    ),
}


@pytest.mark.parametrize("name", sorted(ALTERNATIVE_READINGS))
def test_alternative_parenthesis_readings_do_not_match(name):
    key, edits = ALTERNATIVE_READINGS[name]
    s = PRINTED[key]
    for old, new in edits:
        assert s.count(old) == 1, old
        s = s.replace(old, new)
    assert s.count("(") == s.count(")")
    assert not identical(to_sympy(s, S), chain_expr(key))


# ========================================================================== 3. the errata's evidence
@pytest.mark.parametrize("i", WHEELS)
def test_eq58_printed_sign_contradicts_appendix_b(i):
    """Eqs 58-63 as printed, V^x = R_w (theta_dot + zeta^y), give theta_dot = V^x / R_w - zeta^y:
    Appendix B differs from that by exactly 2 zeta^y, so B uses R_w theta_dot = V^x + R_w zeta^y."""
    ch = derive(i)
    printed = middle_unsteered(i, (ch.V[0] / S["R_w"] - ch.zeta[1]).subs(S["ydot"], 0))
    appendix = to_sympy(repaired(f"theta_dot_{i}"), S)
    assert not identical(appendix, printed)
    assert identical(appendix - printed, 2 * chain_zeta_y(i))


def test_literal_eq7_leaves_contact_z_velocity_at_eq40_angle():
    """With eq 7 read literally (V_eta = R_y(eta) V_w) the contact-frame z velocity at eq 40's angle is
    2 cos(eta) v_z, not 0; with the transpose (conventions §3) it is 0."""
    vx, vz = sp.symbols("v_x v_z", real=True, nonzero=True)
    v_w = sp.Matrix([vx, 0, vz])
    eta = -sp.atan(vz / vx)
    literal = (Ry(eta) * v_w)[2]
    transposed = (Ry(eta).T * v_w)[2]
    assert sp.simplify(transposed) == 0
    assert sp.simplify(literal - 2 * sp.cos(eta) * vz) == 0
    assert sp.simplify(literal) != 0


@pytest.mark.parametrize("key", ["theta_dot_1", "theta_dot_5", "a_11", "a_53", "b_6"])
def test_literal_rotations_do_not_reproduce_appendices(key):
    """Eqs 1-7 read as printed (every rotation the transpose of conventions §3) contradict B and C."""
    i = int(key[-1]) if key.startswith("theta") else int(key[2])
    ch = derive(i, literal=True)
    if key.startswith("theta"):
        lit = ch.x_row.subs(S["ydot"], 0) / S["R_w"]
    else:
        dx, _, _, dw, const = coefficients(ch.z_row)
        lit = {"a_11": dx, "a_53": dw, "b_6": -const}[key]
    assert not identical(middle_unsteered(i, lit), to_sympy(repaired(key), S))


def test_sec24_expanded_matrices_are_transposes_of_eqs_1_4_7():
    """Sec. 2.4 multiplies out eta1_R_w1 w1_R_rk1 rk1_R_bd as these three matrices: they are
    R_y(eta)^T, R_z(psi)^T, R_y(beta)^T, the transposes of what eqs 7, 4 and 1 print."""
    b, p, e = S["beta"], S["psi1"], S["eta1"]
    c, s = sp.cos, sp.sin
    eta_R_w = sp.Matrix([[c(e), 0, -s(e)], [0, 1, 0], [s(e), 0, c(e)]])
    w_R_rk = sp.Matrix([[c(p), s(p), 0], [-s(p), c(p), 0], [0, 0, 1]])
    rk_R_bd = sp.Matrix([[c(b), 0, -s(b)], [0, 1, 0], [s(b), 0, c(b)]])
    assert eta_R_w == Ry(e).T and w_R_rk == Rz(p).T and rk_R_bd == Ry(b).T
    assert eta_R_w != Ry(e) and w_R_rk != Rz(p) and rk_R_bd != Ry(b)


# ============================================================================= 4. step (1) determinant
@pytest.mark.parametrize("i", WHEELS)
def test_straight_step1_determinant_is_cos_psi(i):
    """Wheel i's x-row and z-row in (xdot, zdot) with omega_z = 0: det = P a2 - Q a1 = cos(psi_i)
    exactly, whatever the suspension and contact angles (so it vanishes only at psi_i = +-90 deg)."""
    P, _, Q, _, _ = coefficients(derive(i).x_row)
    a1, _, a2, _, _ = coefficients(derive(i).z_row)
    assert identical(P * a2 - Q * a1, sp.cos(S[f"psi{i}"]))


@pytest.mark.parametrize("preset", PRESETS)
def test_core_straight_determinant_is_cos_psi(preset):
    g = trctl.RoverGeometry.preset(preset)
    p = random_point(np.random.default_rng(11))
    rho = np.stack([p["rho1"], p["rho2"]], axis=1)
    ch = kin.chain(g, p["beta"], rho)
    rho_dot = np.stack([p["rho1_dot"], p["rho2_dot"]], axis=1)
    m = kin.known_motion(ch, p["omega_x"], p["omega_y"], p["beta_dot"], rho_dot)
    r = kin.rows(g, ch, m, per_wheel(p, "psi"), per_wheel(p, "eta"))
    assert_close(r.P * r.a2 - r.Q * r.a1, np.cos(per_wheel(p, "psi")), "det")


# ================================================================================ transcription guard
def _seed() -> Path | None:
    here = Path(__file__).resolve().parents
    for root in (here[1], here[2]):
        if (root / SEED_TEXT).is_file():
            return root / SEED_TEXT
    return None


@pytest.mark.skipif(_seed() is None, reason="the paper's seed text is not in this checkout")
def test_transcription_is_verbatim_from_the_seed():
    text = _seed().read_text()
    missing = [k for k, v in PRINTED.items() if v not in text]
    assert not missing


def test_transcription_covers_appendices_b_c_and_eqs_70_75():
    assert {f"theta_dot_{i}" for i in WHEELS} | set(C_KEYS) | {f"zeta_y_{i}" for i in WHEELS} == set(PRINTED)
    assert len(C_KEYS) == 24
