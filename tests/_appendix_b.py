"""The paper's Appendix B (wheel rates), Appendix C (z-row coefficients) and eqs 70-75 (zeta^y), as printed.

``PRINTED`` holds each equation's LaTeX *verbatim* from the seed text
(``shared/seed/000_5bbdfa4ffe17019e.txt``; ``tests/test_symbolic.py`` checks the copy when the seed is
present), so the transcription itself cannot introduce a typo. ``to_sympy`` turns the right-hand side into
a sympy expression with a small purpose-built converter (the seed's LaTeX uses only products, sums,
``\\cos``, ``\\sin`` and a fixed set of symbols, so nothing general is needed). ``REPAIRS`` lists, per
equation, the minimal textual edits that make it agree with the rigid-body chain of
``docs/conventions.md``; each edit must match exactly once, and the test proves both that the printed text
is wrong (or unreadable) and that the repaired one is right. The paper writes ``x_od, y_of, z_od`` in
Appendix C for ``X_od, Y_of, Z_od``; the converter maps both spellings to the same symbol.

Symbol names are those of ``trctl.RoverGeometry`` for the geometry (``l_fd``, ``kappa1``, ..., ``R_w``) and
``xdot, ydot, zdot, omega_x, omega_y, omega_z, beta, beta_dot, rho1, rho2, rho1_dot, rho2_dot, eta<i>,
psi<i>`` for the rest (paper wheel index i = 1..6).
"""

from __future__ import annotations

import io
import re
import tokenize
from dataclasses import dataclass

import sympy as sp

__all__ = ["LABELS", "PRINTED", "REPAIRS", "Repair", "repaired", "rhs_python", "to_sympy"]

PRINTED: dict[str, str] = {
    "theta_dot_1": (
        r"\begin{aligned} \dot{\theta}_1 = & ((\cos(\beta)\sin(\eta_1) + "
        r"\cos(\eta_1)\cos(\psi_1)\sin(\beta))(\omega_y X_{od} - \dot{z} + \omega_x Y_{of} \\ & + "
        r"l_{fd}\cos(\beta - \kappa_1)(\dot{\beta} + \omega_y)) \\ & - (\sin(\beta)\sin(\eta_1) - "
        r"\cos(\beta)\cos(\eta_1)\cos(\psi_1))(\dot{x} + \omega_y Z_{od} + Y_{of}\omega_z \\ & - "
        r"l_{fd}\sin(\beta - \kappa_1)(\dot{\beta} + \omega_y)) \\ & + R_w(\cos(\psi_1)(\dot{\beta} + "
        r"\omega_y) - \omega_x \cos(\beta)\sin(\psi_1) + \omega_z \sin(\beta)\sin(\psi_1)) \\ & + "
        r"\cos(\eta_1)\sin(\psi_1)(-\omega_x Z_{od} + X_{od}\omega_z \\ & + l_{fd}\omega_z \cos(\beta "
        r"- \kappa_1) + l_{fd}\omega_x \sin(\beta - \kappa_1))/R_w. \end{aligned} \quad (B1)"
    ),
    "theta_dot_2": (
        r"\begin{aligned} \dot{\theta}_2 = & ((\sin(\beta)\sin(\eta_2) + "
        r"\cos(\beta)\cos(\eta_2)\cos(\psi_2))(\dot{x} + \omega_y Z_{od} - Y_{of}\omega_z \\ & - "
        r"l_{fd}\sin(\beta + \kappa_1)(\dot{\beta} - \omega_y)) \\ & - R_w(\cos(\psi_2)(\dot{\beta} - "
        r"\omega_y) + \omega_x \cos(\beta)\sin(\psi_2) \\ & + \omega_z \sin(\beta)\sin(\psi_2)) - "
        r"(\cos(\beta)\sin(\eta_2) - \cos(\eta_2) \\ & \cos(\psi_2)\sin(\beta))(\dot{z} - \omega_y "
        r"X_{od} + \omega_x Y_{of} \\ & + l_{fd}\cos(\beta + \kappa_1)(\dot{\beta} - \omega_y)) + "
        r"\cos(\eta_2)\sin(\psi_2)(X_{od}\omega_z - \omega_x Z_{od} \\ & + l_{fd}\omega_z \cos(\beta + "
        r"\kappa_1) - l_{fd}\omega_x \sin(\beta + \kappa_1))/R_w. \end{aligned}"
    ),
    "theta_dot_3": (
        r"\begin{aligned} \dot{\theta}_3 = & (R_w(\dot{\beta} + \omega_y + \dot{\rho}_1) + "
        r"\dot{x}\cos(\beta + \eta_3 + \rho_1) - \dot{z}\sin(\beta + \eta_3 + \rho_1) \\ & + "
        r"\dot{\beta}l_{db}\sin(\kappa_2 - \eta_3 - \rho_1) \\ & + l_{db}\omega_y \sin(\kappa_2 - "
        r"\eta_3 - \rho_1) + \omega_y Z_{od}\cos(\beta + \eta_3 + \rho_1) \\ & + Y_{om}\omega_z "
        r"\cos(\beta + \eta_3 + \rho_1) + \omega_y X_{od}\sin(\beta + \eta_3 + \rho_1) \\ & + \omega_x "
        r"Y_{om}\sin(\beta + \eta_3 + \rho_1) + \dot{\beta}l_{bm}\sin(\kappa_3 + \eta_3) \\ & + "
        r"l_{bm}\omega_y \sin(\kappa_3 + \eta_3) + l_{bm}\dot{\rho}_1 \sin(\kappa_3 + \eta_3))/R_w. "
        r"\end{aligned} \quad (B2)"
    ),
    "theta_dot_4": (
        r"\begin{aligned} \dot{\theta}_4 = & (\dot{x}\cos(\beta - \eta_4 - \rho_2) + \dot{z}\sin(\beta "
        r"- \eta_4 - \rho_2) + R_w(\omega_y - \dot{\beta} + \dot{\rho}_2) \\ & - "
        r"\dot{\beta}l_{db}\sin(\kappa_2 - \eta_4 - \rho_2) \\ & + \omega_y Z_{od}\cos(\beta - \eta_4 "
        r"- \rho_2) - Y_{om}\omega_z \cos(\beta - \eta_4 - \rho_2) \\ & + l_{db}\omega_y \sin(\kappa_2 "
        r"- \eta_4 - \rho_2) - \omega_y X_{od}\sin(\beta - \eta_4 - \rho_2) \\ & + \omega_x "
        r"Y_{om}\sin(\beta - \eta_4 - \rho_2) - \dot{\beta}l_{bm}\sin(\kappa_3 + \eta_4) \\ & + "
        r"l_{bm}\omega_y \sin(\kappa_3 + \eta_4) + l_{bm}\dot{\rho}_2 \sin(\kappa_3 + \eta_4))/R_w. "
        r"\end{aligned} \quad (B3)"
    ),
    "theta_dot_5": (
        r"\begin{aligned} \dot{\theta}_5 = & -((\cos(\beta)(\cos(\rho_1)\sin(\eta_5) + "
        r"\cos(\eta_5)\cos(\psi_5)\sin(\rho_1)) \\ & - \sin(\beta)(\sin(\eta_5)\sin(\rho_1) - "
        r"\cos(\eta_5)\cos(\psi_5)\cos(\rho_1))) \\ & (\dot{z} - \omega_y X_{od} - \omega_x Y_{or} + "
        r"\dot{\beta}l_{br}\cos(\beta + \kappa_4 + \rho_1) \\ & + l_{br}\omega_y \cos(\beta + \kappa_4 "
        r"+ \rho_1) + l_{br}\dot{\rho}_1 \cos(\beta + \kappa_4 + \rho_1) \\ & + "
        r"\dot{\beta}l_{db}\cos(\beta + \kappa_2) + l_{db}\omega_y \cos(\beta + \kappa_2)) \\ & - "
        r"R_w(\cos(\psi_5)(\dot{\beta} + \omega_y + \dot{\rho}_1) - \omega_x \cos(\beta + "
        r"\rho_1)\sin(\psi_5) \\ & + \omega_z \sin(\beta + \rho_1)\sin(\psi_5)) \\ & + "
        r"(\cos(\beta)(\sin(\eta_5)\sin(\rho_1) - \cos(\eta_5)\cos(\psi_5)\cos(\rho_1)) \\ & + "
        r"\sin(\beta)(\cos(\rho_1)\sin(\eta_5) \\ & + \cos(\eta_5)\cos(\psi_5)\sin(\rho_1))(\dot{x} + "
        r"\omega_y Z_{od} + Y_{or}\omega_z \\ & + \dot{\beta}l_{br}\sin(\beta + \kappa_4 + \rho_1) + "
        r"l_{br}\omega_y \sin(\beta + \kappa_4 + \rho_1) \\ & + l_{br}\dot{\rho}_1 \sin(\beta + "
        r"\kappa_4 + \rho_1) + \dot{\beta}l_{db}\sin(\beta + \kappa_2) \\ & + l_{db}\omega_y "
        r"\sin(\beta + \kappa_2)) + \cos(\eta_5)\sin(\psi_5)(\omega_x Z_{od} - X_{od}\omega_z \\ & + "
        r"l_{br}\omega_z \cos(\beta + \kappa_4 + \rho_1) + l_{br}\omega_x \sin(\beta + \kappa_4 + "
        r"\rho_1) \\ & + l_{db}\omega_z \cos(\beta + \kappa_2) + l_{db}\omega_x \sin(\beta + "
        r"\kappa_2))/R_w. \end{aligned} \quad (B4)"
    ),
    "theta_dot_6": (
        r"\begin{aligned} \dot{\theta}_6 = & -((\cos(\beta)(\cos(\rho_2)\sin(\eta_6) + "
        r"\cos(\eta_6)\cos(\psi_6)\sin(\rho_2)) \\ & + \sin(\beta)(\sin(\eta_6)\sin(\rho_2) - "
        r"\cos(\eta_6)\cos(\psi_6)\cos(\rho_2))) \\ & (\dot{z} - \omega_y X_{od} + \omega_x Y_{or} + "
        r"l_{br}\dot{\rho}_2 \cos(\beta - \kappa_4 - \rho_2) \\ & - \dot{\beta}l_{db}\cos(\beta - "
        r"\kappa_2) + l_{db}\omega_y \cos(\beta - \kappa_2) \\ & - \dot{\beta}l_{br}\cos(\beta - "
        r"\kappa_4 - \rho_2) + l_{br}\omega_y \cos(\beta - \kappa_4 - \rho_2)) \\ & + R_w(\omega_x "
        r"\sin(\psi_6)\cos(\beta - \rho_2) - \cos(\psi_6)(\omega_y - \dot{\beta} + \dot{\rho}_2) \\ & "
        r"+ \omega_z \sin(\beta - \rho_2)\sin(\psi_6)) + (\cos(\beta)(\sin(\eta_6)\sin(\rho_2) \\ & - "
        r"\cos(\eta_6)\cos(\psi_6)\cos(\rho_2)) - \sin(\beta)(\cos(\rho_2)\sin(\eta_6) \\ & + "
        r"\cos(\eta_6)\cos(\psi_6)\sin(\rho_2))(\dot{x} + \omega_y Z_{od} - Y_{or}\omega_z \\ & + "
        r"\dot{\beta}l_{br}\sin(\beta - \kappa_4 - \rho_2) - l_{br}\omega_y \sin(\beta - \kappa_4 - "
        r"\rho_2) \\ & - l_{br}\dot{\rho}_2 \sin(\beta - \kappa_4 - \rho_2) + "
        r"\dot{\beta}l_{db}\sin(\beta - \kappa_2) \\ & - l_{db}\omega_y \sin(\beta - \kappa_2)) - "
        r"\cos(\eta_6)\sin(\psi_6)(X_{od}\omega_z - \omega_x Z_{od} \\ & - l_{br}\omega_z \cos(\beta - "
        r"\kappa_4 - \rho_2) + l_{br}\omega_x \sin(\beta - \kappa_4 - \rho_2) \\ & - l_{db}\omega_z "
        r"\cos(\beta - \kappa_2) + l_{db}\omega_x \sin(\beta - \kappa_2))/R_w. \end{aligned} \quad "
        r"(B5)"
    ),
    "a_11": (r"a_{11} = \cos(\eta_1)\sin(\beta) + \cos(\beta)\cos(\psi_1)\sin(\eta_1), \quad (C1)"),
    "a_12": (r"a_{12} = \cos(\beta)\cos(\eta_1) - \cos(\psi_1)\sin(\beta)\sin(\eta_1), \quad (C2)"),
    "a_13": (
        r"a_{13} = y_{of} (\cos(\eta_1) \sin(\beta) + \cos(\beta) \cos(\psi_1) \sin(\eta_1)) + "
        r"\sin(\eta_1) \sin(\psi_1) (x_{od} + l_{fd} \cos(\beta - \kappa_1)), \quad (C3)"
    ),
    "b_1": (
        r"b_1 = (\cos(\beta) \cos(\eta_1) - \cos(\psi_1) \sin(\beta) \sin(\eta_1)) (\omega_y x_{od} + "
        r"\omega_x y_{of} + l_{fd} \cos(\beta - \kappa_1) (\dot{\beta} + \omega_y)) - (\cos(\eta_1) "
        r"\sin(\beta) + \cos(\beta) \cos(\psi_1) \sin(\eta_1)) (\omega_y z_{od} - l_{fd} \sin(\beta - "
        r"\kappa_1) (\dot{\beta} + \omega_y)) + \sin(\eta_1) \sin(\psi_1) (\omega_x z_{od} - l_{fd} "
        r"\omega_x \sin(\beta - \kappa_1)), \quad (C4)"
    ),
    "a_21": (r"a_{21} = \cos(\beta) \cos(\psi_2) \sin(\eta_2) - \cos(\eta_2) \sin(\beta), \quad (C5)"),
    "a_22": (r"a_{22} = \cos(\beta) \cos(\eta_2) + \cos(\psi_2) \sin(\beta) \sin(\eta_2), \quad (C6)"),
    "a_23": (
        r"a_{23} = y_{of} (\cos(\eta_2) \sin(\beta) - \cos(\beta) \cos(\psi_2) \sin(\eta_2)) + "
        r"\sin(\eta_2) \sin(\psi_2) (x_{od} + l_{fd} \cos(\beta + \kappa_1)), \quad (C7)"
    ),
    "b_2": (
        r"b_2 = (\cos(\eta_2) \sin(\beta) - \cos(\beta) \cos(\psi_2) \sin(\eta_2)) (\omega_y z_{od} - "
        r"l_{fd} \sin(\beta + \kappa_1) (\dot{\beta} - \omega_y)) - (\cos(\beta) \cos(\eta_2) + "
        r"\cos(\psi_2) \sin(\beta) \sin(\eta_2)) (\omega_x y_{of} - \omega_y x_{od} + l_{fd} "
        r"\cos(\beta + \kappa_1) (\dot{\beta} - \omega_y)) + \sin(\eta_2) \sin(\psi_2) (\omega_x "
        r"z_{od} + l_{fd} \omega_x \sin(\beta + \kappa_1)), \quad (C8)"
    ),
    "a_31": (r"a_{31} = \sin(\beta + \eta_3 + \rho_1), \quad (C9)"),
    "a_32": (r"a_{32} = \cos(\beta + \eta_3 + \rho_1), \quad (C10)"),
    "a_33": (r"a_{33} = y_{om} \sin(\beta + \eta_3 + \rho_1), \quad (C11)"),
    "b_3": (
        r"b_3 = \omega_y x_{od} \cos(\beta + \eta_3 + \rho_1) + \omega_x y_{om} \cos(\beta + \eta_3 + "
        r"\rho_1) - \omega_y z_{od} \sin(\beta + \eta_3 + \rho_1) - \dot{\beta} l_{db} \cos(\eta_3 - "
        r"\kappa_2 + \rho_1) - l_{db} \omega_y \cos(\eta_3 - \kappa_2 + \rho_1) + \dot{\beta} l_{bm} "
        r"\cos(\eta_3 + \kappa_3) + l_{bm} \omega_y \cos(\eta_3 + \kappa_3) + l_{bm} \dot{\rho}_1 "
        r"\cos(\eta_3 + \kappa_3), \quad (C12)"
    ),
    "a_41": (r"a_{41} = \sin(\eta_4 - \beta + \rho_2), \quad (C13)"),
    "a_42": (r"a_{42} = \cos(\eta_4 - \beta + \rho_2), \quad (C14)"),
    "a_43": (r"a_{43} = -y_{om} \sin(\eta_4 - \beta + \rho_2), \quad (C15)"),
    "b_4": (
        r"b_4 = \dot{\beta} l_{db} \cos(\eta_4 - \kappa_2 + \rho_2) - l_{db} \omega_y \cos(\eta_4 - "
        r"\kappa_2 + \rho_2) + \omega_y x_{od} \cos(\eta_4 - \beta + \rho_2) - \omega_x y_{om} "
        r"\cos(\eta_4 - \beta + \rho_2) - \omega_y z_{od} \sin(\eta_4 - \beta + \rho_2) - \dot{\beta} "
        r"l_{bm} \cos(\eta_4 + \kappa_3) + l_{bm} \omega_y \cos(\eta_4 + \kappa_3) + l_{bm} "
        r"\dot{\rho}_2 \cos(\eta_4 + \kappa_3), \quad (C16)"
    ),
    "a_51": (
        r"a_{51} = \cos(\beta) (\cos(\eta_5) \sin(\rho_1) + \cos(\psi_5) \cos(\rho_1) \sin(\eta_5)) + "
        r"\sin(\beta) (\cos(\eta_5) \cos(\rho_1) - \cos(\psi_5) \sin(\eta_5) \sin(\rho_1)), \quad "
        r"(C17)"
    ),
    "a_52": (
        r"a_{52} = \cos(\beta) (\cos(\eta_5) \cos(\rho_1) - \cos(\psi_5) \sin(\eta_5) \sin(\rho_1)) - "
        r"\sin(\beta) (\cos(\eta_5) \sin(\rho_1) + \cos(\psi_5) \cos(\rho_1) \sin(\eta_5)), \quad "
        r"(C18)"
    ),
    "a_53": (
        r"a_{53} = y_{or} (\cos(\beta) (\cos(\eta_5) \sin(\rho_1) + \cos(\psi_5) \cos(\rho_1) "
        r"\sin(\eta_5)) + \sin(\beta) (\cos(\eta_5) \cos(\rho_1) - \cos(\psi_5) \sin(\eta_5) "
        r"\sin(\rho_1)) - \sin(\eta_5) \sin(\psi_5) (l_{db} \cos(\beta + \kappa_2) - x_{od} + l_{br} "
        r"\cos(\beta + \kappa_4 + \rho_1))), \quad (C19)"
    ),
    "b_5": (
        r"b_5 = \omega_x \sin(\eta_5) \sin(\psi_5) (z_{od} + l_{db} \sin(\beta + \kappa_2) + l_{br} "
        r"\sin(\beta + \kappa_4 + \rho_1)) - (\cos(\beta) (\cos(\eta_5) \sin(\rho_1) + \cos(\psi_5) "
        r"\cos(\rho_1) \sin(\eta_5)) + \sin(\beta) (\cos(\eta_5) \cos(\rho_1) - \cos(\psi_5) "
        r"\sin(\eta_5) \sin(\rho_1))) (\omega_y z_{od} + \dot{\beta} l_{br} \sin(\beta + \kappa_4 + "
        r"\rho_1) + l_{br} \omega_y \sin(\beta + \kappa_4 + \rho_1) + l_{br} \dot{\rho}_1 \sin(\beta + "
        r"\kappa_4 + \rho_1) + \dot{\beta} l_{db} \sin(\beta + \kappa_2) + l_{db} \omega_y \sin(\beta "
        r"+ \kappa_2)) - (\cos(\beta) (\cos(\eta_5) \cos(\rho_1) - \cos(\psi_5) \sin(\eta_5) "
        r"\sin(\rho_1)) - \sin(\beta) (\cos(\eta_5) \sin(\rho_1) + \cos(\psi_5) \cos(\rho_1) "
        r"\sin(\eta_5))) (\dot{\beta} l_{br} \cos(\beta + \kappa_4 + \rho_1) - \omega_x y_{or} - "
        r"\omega_y x_{od} + l_{br} \omega_y \cos(\beta + \kappa_4 + \rho_1) + l_{br} \dot{\rho}_1 "
        r"\cos(\beta + \kappa_4 + \rho_1) + \dot{\beta} l_{db} \cos(\beta + \kappa_2) + l_{db} "
        r"\omega_y \cos(\beta + \kappa_2)), \quad (C20)"
    ),
    "a_61": (
        r"a_{61} = \cos(\beta) (\cos(\eta_6) \sin(\rho_2) + \cos(\psi_6) \cos(\rho_2) \sin(\eta_6)) - "
        r"\sin(\beta) (\cos(\eta_6) \cos(\rho_2) - \cos(\psi_6) \sin(\eta_6) \sin(\rho_2)), \quad "
        r"(C21)"
    ),
    "a_62": (
        r"a_{62} = \cos(\beta) (\cos(\eta_6) \cos(\rho_2) - \cos(\psi_6) \sin(\eta_6) \sin(\rho_2)) + "
        r"\sin(\beta) (\cos(\eta_6) \sin(\rho_2) + \cos(\psi_6) \cos(\rho_2) \sin(\eta_6)), \quad "
        r"(C22)"
    ),
    "a_63": (
        r"a_{63} = -y_{or} (\cos(\beta) (\cos(\eta_6) \sin(\rho_2) + \cos(\psi_6) \cos(\rho_2) "
        r"\sin(\eta_6)) - \sin(\beta) (\cos(\eta_6) \cos(\rho_2) - \cos(\psi_6) \sin(\eta_6) "
        r"\sin(\rho_2))) - \sin(\eta_6) \sin(\psi_6) (l_{br} \cos(\kappa_4 - \beta + \rho_2) - x_{od} "
        r"+ l_{db} \cos(\beta - \kappa_2)), \quad (C23)"
    ),
    "b_6": (
        r"b_6 = \sin(\eta_6) \sin(\psi_6) (\omega_x z_{od} - l_{db} \omega_x \sin(\beta - \kappa_2) + "
        r"l_{br} \omega_x \sin(\kappa_4 - \beta + \rho_2)) - (\cos(\beta) (\cos(\eta_6) \sin(\rho_2) + "
        r"\cos(\psi_6) \cos(\rho_2) \sin(\eta_6)) - \sin(\beta) (\cos(\eta_6) \cos(\rho_2) - "
        r"\cos(\psi_6) \sin(\eta_6) \sin(\rho_2))) (\omega_y z_{od} + \dot{\beta} l_{db} \sin(\beta - "
        r"\kappa_2) - l_{db} \omega_y \sin(\beta - \kappa_2) - \dot{\beta} l_{br} \sin(\kappa_4 - "
        r"\beta + \rho_2) + l_{br} \omega_y \sin(\kappa_4 - \beta + \rho_2) + l_{br} \dot{\rho}_2 "
        r"\sin(\kappa_4 - \beta + \rho_2)) - (\cos(\beta) (\cos(\eta_6) \cos(\rho_2) - \cos(\psi_6) "
        r"\sin(\eta_6) \sin(\rho_2)) + \sin(\beta) (\cos(\eta_6) \sin(\rho_2) + \cos(\psi_6) "
        r"\cos(\rho_2) \sin(\eta_6))) (\omega_x y_{or} - \omega_y x_{od} - \dot{\beta} l_{db} "
        r"\cos(\beta - \kappa_2) + l_{db} \omega_y \cos(\beta - \kappa_2) - \dot{\beta} l_{br} "
        r"\cos(\kappa_4 - \beta + \rho_2) + l_{br} \omega_y \cos(\kappa_4 - \beta + \rho_2) + l_{br} "
        r"\dot{\rho}_2 \cos(\kappa_4 - \beta + \rho_2)). \quad (C24)"
    ),
    "zeta_y_1": (
        r"\zeta_1^y = (\omega_y + \dot{\beta}) \cos(\psi_1) - (\omega_x \cos(\beta)) - \omega_z "
        r"\sin(\beta) \sin(\psi_1), \quad (70)"
    ),
    "zeta_y_2": (
        r"\zeta_2^y = (\omega_y - \dot{\beta}) \cos(\psi_2) - (\omega_x \cos(\beta)) + \omega_z "
        r"\sin(\beta) \sin(\psi_2), \quad (71)"
    ),
    "zeta_y_3": (r"\zeta_3^y = \omega_x + \dot{\beta} + \dot{\rho}_1, \quad (72)"),
    "zeta_y_4": (r"\zeta_4^y = \omega_x - \dot{\beta} + \dot{\rho}_2, \quad (73)"),
    "zeta_y_5": (
        r"\zeta_5^y = (\omega_x + \dot{\beta} + \dot{\rho}_1) \cos(\psi_5) - (\omega_x \cos(\beta + "
        r"\rho_1) - \omega_z \sin(\beta + \rho_1)) \sin(\psi_5), \quad (74)"
    ),
    "zeta_y_6": (
        r"\zeta_6^y = (\omega_x - \dot{\beta} + \dot{\rho}_2) \cos(\psi_6) - (\omega_x \cos(\rho_2 - "
        r"\beta) - \omega_z \sin(\rho_2 - \beta)) \sin(\psi_6). \quad (75)"
    ),
}

#: The paper's own equation labels. The wheel-2 rate is printed without one; B2-B5 are wheels 3-6.
LABELS: dict[str, str] = {
    "theta_dot_1": "B1",
    "theta_dot_2": "unlabelled (between B1 and B2)",
    "theta_dot_3": "B2",
    "theta_dot_4": "B3",
    "theta_dot_5": "B4",
    "theta_dot_6": "B5",
    **{f"{n}_{i}{j}": f"C{4 * (i - 1) + j}" for i in range(1, 7) for n, j in (("a", 1), ("a", 2), ("a", 3))},
    **{f"b_{i}": f"C{4 * i}" for i in range(1, 7)},
    **{f"zeta_y_{i}": str(69 + i) for i in range(1, 7)},
}


@dataclass(frozen=True)
class Repair:
    """Replace ``old`` (which must occur exactly once in the printed LaTeX) by ``new``; ``why`` says so."""

    old: str
    new: str
    why: str


_CLOSE_NUMERATOR = Repair(
    "))/R_w.",
    ")))/R_w.",
    "the numerator's opening parenthesis is never closed: close it before /R_w, so the whole numerator "
    "is over R_w (the only balanced reading that matches the chain; closing it after /R_w divides only "
    "the last term)",
)

#: Minimal repairs per equation (equations not listed match the chain as printed).
REPAIRS: dict[str, tuple[Repair, ...]] = {
    # Not in the errata's list: B1 has the same unclosed numerator parenthesis as theta_dot_2.
    "theta_dot_1": (_CLOSE_NUMERATOR,),
    "theta_dot_2": (_CLOSE_NUMERATOR,),
    "theta_dot_5": (
        Repair(
            r"\sin(\rho_1))(\dot{x}",
            r"\sin(\rho_1)))(\dot{x}",
            "the factor (cos(beta)(...) + sin(beta)(...)) in front of (xdot + ...) is never closed; "
            "close it before that bracket, as its twin before (zdot - ...) is",
        ),
        Repair(
            "))/R_w.",
            ")))/R_w.",
            "close the parenthesis opened by the leading -( before /R_w: the minus and the division "
            "apply to the whole numerator",
        ),
    ),
    "theta_dot_6": (
        Repair(
            r"\sin(\rho_2))(\dot{x}",
            r"\sin(\rho_2)))(\dot{x}",
            "as B4: close the factor in front of (xdot + ...)",
        ),
        Repair(
            "))/R_w.",
            ")))/R_w.",
            "as B4: the leading minus and /R_w apply to the whole numerator",
        ),
    ),
    "a_53": (
        Repair(
            r"\sin(\rho_1)) - \sin(\eta_5) \sin(\psi_5) (l_{db}",
            r"\sin(\rho_1))) - \sin(\eta_5) \sin(\psi_5) (l_{db}",
            "C19: y_or multiplies a_51 only; the parenthesis closing it sits at the end of the equation "
            "instead (y_or * a51 - sin eta5 sin psi5 (...), as C23 has it for wheel 6)",
        ),
        Repair(r"\rho_1))), \quad", r"\rho_1)), \quad", "C19: the misplaced closing parenthesis"),
    ),
    "zeta_y_1": (
        Repair(
            r"- (\omega_x \cos(\beta)) - \omega_z \sin(\beta) \sin(\psi_1)",
            r"- (\omega_x \cos(\beta) - \omega_z \sin(\beta)) \sin(\psi_1)",
            "eq 70: the bracket closes too early; sin(psi1) multiplies both terms",
        ),
    ),
    "zeta_y_2": (
        Repair(
            r"- (\omega_x \cos(\beta)) + \omega_z \sin(\beta) \sin(\psi_2)",
            r"- (\omega_x \cos(\beta) + \omega_z \sin(\beta)) \sin(\psi_2)",
            "eq 71: the bracket closes too early; sin(psi2) multiplies both terms",
        ),
    ),
    "zeta_y_3": (
        Repair(r"= \omega_x + \dot{\beta}", r"= \omega_y + \dot{\beta}", "eq 72: omega_x for omega_y"),
    ),
    "zeta_y_4": (
        Repair(r"= \omega_x - \dot{\beta}", r"= \omega_y - \dot{\beta}", "eq 73: omega_x for omega_y"),
    ),
    "zeta_y_5": (
        Repair(r"= (\omega_x + \dot{\beta}", r"= (\omega_y + \dot{\beta}", "eq 74: omega_x for omega_y"),
    ),
    "zeta_y_6": (
        Repair(r"= (\omega_x - \dot{\beta}", r"= (\omega_y - \dot{\beta}", "eq 75: omega_x for omega_y"),
    ),
}


def repaired(key: str) -> str:
    """The LaTeX of ``key`` with its ``REPAIRS`` applied; each edit must match exactly once."""
    s = PRINTED[key]
    for r in REPAIRS.get(key, ()):
        n = s.count(r.old)
        if n != 1:
            raise ValueError(f"{key}: repair {r.old!r} matches {n} times, expected once")
        s = s.replace(r.old, r.new)
    return s


# Order matters: dotted and indexed forms before the bare symbols they contain.
_TOKENS = (
    (r"\\dot\{x\}", "xdot"),
    (r"\\dot\{y\}", "ydot"),
    (r"\\dot\{z\}", "zdot"),
    (r"\\dot\{\\beta\}", "beta_dot"),
    (r"\\dot\{\\rho\}_([12])", r"rho\1_dot"),
    (r"\\omega_([xyz])", r"omega_\1"),
    (r"\\beta", "beta"),
    (r"\\rho_([12])", r"rho\1"),
    (r"\\eta_([1-6])", r"eta\1"),
    (r"\\psi_([1-6])", r"psi\1"),
    (r"\\kappa_([1-4])", r"kappa\1"),
    (r"[Xx]_\{od\}", "X_od"),
    (r"[Zz]_\{od\}", "Z_od"),
    (r"[Yy]_\{o([fmr])\}", r"Y_o\1"),
    (r"l_\{(fd|db|bm|br)\}", r"l_\1"),
    (r"R_w", "R_w"),
    (r"\\(cos|sin)", r"\1"),
)
_FUNCS = {"cos": sp.cos, "sin": sp.sin}


def rhs_python(latex: str) -> str:
    """The right-hand side of one printed equation as a Python expression (explicit ``*``).

    Raises ``ValueError`` on LaTeX it does not know, and ``tokenize.TokenError`` on unbalanced
    parentheses (how the unrepaired B1, theta_dot_2, B4 and B5 fail).
    """
    s = latex.strip()
    s = re.sub(r"\\quad\s*\((?:[BC])?\d+\)$", "", s)
    for junk in (r"\begin{aligned}", r"\end{aligned}", "&", "\\\\"):
        s = s.replace(junk, " ")
    s = s.split("=", 1)[1].strip().rstrip(".,")
    for pat, rep in _TOKENS:
        s = re.sub(pat, f" {rep} ", s)
    if re.search(r"[\\{}^]", s):
        raise ValueError(f"unconverted LaTeX left in {s!r}")
    toks = [
        t
        for t in tokenize.generate_tokens(io.StringIO(s).readline)
        if t.type in (tokenize.NAME, tokenize.NUMBER, tokenize.OP)
    ]
    out: list[str] = []
    prev: tokenize.TokenInfo | None = None
    for t in toks:
        # Juxtaposition is multiplication, except a function name followed by its argument bracket.
        left = prev is not None and (
            (prev.type in (tokenize.NAME, tokenize.NUMBER) and prev.string not in _FUNCS)
            or prev.string == ")"
        )
        if left and (t.type in (tokenize.NAME, tokenize.NUMBER) or t.string == "("):
            out.append("*")
        out.append(t.string)
        prev = t
    return " ".join(out)


def to_sympy(latex: str, symbols: dict[str, sp.Symbol]) -> sp.Expr:
    """The right-hand side of ``latex`` as a sympy expression over ``symbols`` (unknown names raise)."""
    py = rhs_python(latex)
    names = set(re.findall(r"[A-Za-z_]\w*", py)) - set(_FUNCS)
    unknown = names - set(symbols)
    if unknown:
        raise ValueError(f"unknown symbols {sorted(unknown)} in {py!r}")
    return sp.parse_expr(py, local_dict=dict(symbols), global_dict={**_FUNCS, "Integer": sp.Integer})
