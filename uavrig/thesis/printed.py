"""The numbers the thesis prints, as it prints them: Appendix B's matrices and the pole sets.

Plain data (no imports beyond the standard library): each value keeps its printed text, so a
comparison can round to the printed digits (:func:`decimals`). Used by :mod:`uavrig.thesis.table`
and the tests that hold the reproduction to those digits.
"""

from __future__ import annotations

#: Appendix B, A_c (8 x 8) as printed (two decimals).
A_C: tuple[tuple[str, ...], ...] = (
    ("0.00", "0.00", "0.00", "0.00", "1.00", "0.00", "0.00", "0.00"),
    ("0.00", "0.00", "0.00", "0.00", "0.00", "1.00", "0.00", "0.00"),
    ("0.00", "0.00", "0.00", "0.00", "0.00", "0.00", "1.00", "0.00"),
    ("0.00", "0.00", "0.00", "0.00", "0.00", "0.00", "0.00", "1.00"),
    ("0.00", "0.00", "-8.35", "1.43", "-0.02", "0.00", "0.01", "0.00"),
    ("0.00", "0.00", "0.00", "0.00", "0.00", "-0.16", "0.00", "0.00"),
    ("0.00", "0.00", "-5.33", "6.33", "0.05", "0.00", "-0.58", "0.02"),
    ("0.00", "0.00", "6.21", "-26.54", "0.01", "0.00", "0.02", "-0.07"),
)
#: Appendix B, B_c (8 x 2).
B_C: tuple[tuple[str, ...], ...] = (
    ("0.00", "0.00"), ("0.00", "0.00"), ("0.00", "0.00"), ("0.00", "0.00"),
    ("0.00", "-1.14"), ("0.52", "0.00"), ("0.00", "44.44"), ("0.00", "-1.28"),
)
#: Appendix B, A_d (8 x 8) at Ts = 0.05 s (MATLAB c2d, zero-order hold).
A_D: tuple[tuple[str, ...], ...] = (
    ("1.00", "0.00", "-0.01", "0.00", "0.05", "0.00", "-0.00", "0.00"),
    ("0.00", "1.00", "0.00", "0.00", "0.00", "0.05", "0.00", "0.00"),
    ("0.00", "0.00", "0.99", "0.01", "0.00", "0.00", "0.05", "0.00"),
    ("0.00", "0.00", "0.01", "0.97", "0.00", "0.00", "0.00", "0.05"),
    ("0.00", "0.00", "-0.42", "0.07", "1.00", "0.00", "-0.01", "0.00"),
    ("0.00", "0.00", "0.00", "0.00", "0.00", "0.99", "0.00", "0.00"),
    ("0.00", "0.00", "-0.26", "0.31", "0.00", "0.00", "0.97", "0.01"),
    ("0.00", "0.00", "0.31", "-1.31", "0.00", "0.00", "0.01", "0.96"),
)
#: Appendix B, B_d (8 x 2).
B_D: tuple[tuple[str, ...], ...] = (
    ("0.00", "-0.00"), ("0.00", "0.00"), ("0.00", "0.05"), ("0.00", "-0.00"),
    ("0.00", "-0.06"), ("0.03", "0.00"), ("0.00", "2.19"), ("0.00", "-0.06"),
)
APPENDIX_B: dict[str, tuple[tuple[str, ...], ...]] = {"A_c": A_C, "B_c": B_C, "A_d": A_D, "B_d": B_D}

#: Closed-loop poles of the LQR designs as printed (eq. 54, 57, 60), conjugate pairs once (+ imaginary part).
LQR_POLES: dict[str, tuple[str, ...]] = {
    "design1": ("0.937+0.245j", "0.918+0.149j", "0.867+0.144j", "0.848+0.066j", "0.743", "0.002"),
    "design2": ("0.95+0.241j", "0.866+0.235j", "0.749+0.088j", "0.625+0.291j", "0.423", "0.00"),
    "design3": ("0.954+0.242j", "0.852+0.246j", "0.722+0.089j", "0.541+0.304j", "0.323", "0.0"),
}
#: Where each LQR pole set is printed.
LQR_EQUATIONS: dict[str, str] = {"design1": "eq. 54", "design2": "eq. 57", "design3": "eq. 60"}
#: The requested pole-placement sets (eq. 38, 40, 42), conjugate pairs once.
PLACE_POLES: dict[str, tuple[str, ...]] = {
    "poles1": ("0.6", "0.61", "0.9+0.15j", "0.9", "0.91", "0.7+0.2j", "0.0", "0.0"),
    "poles2": ("0.9", "0.91", "0.95+0.25j", "0.9", "0.91", "0.8+0.2j", "0.0", "0.0"),
    "poles3": ("0.7+0.3j", "0.9+0.25j", "0.9+0.1j", "0.8+0.2j", "0.0", "0.0"),
}
PLACE_EQUATIONS: dict[str, str] = {"poles1": "eq. 38", "poles2": "eq. 40", "poles3": "eq. 42"}


def decimals(text: str) -> int:
    """Number of digits after the point in a printed number ("0.95" -> 2, "0.0" -> 1, "1" -> 0)."""
    return len(text.split(".")[1]) if "." in text else 0


def parse_pole(text: str) -> tuple[float, float, int, int]:
    """(real, imag, decimals of the real part, decimals of the imaginary part) of a printed pole."""
    t = text.rstrip("j")
    if "+" in t:
        re, im = t.split("+")
        return float(re), float(im), decimals(re), decimals(im)
    return float(t), 0.0, decimals(t), 0


def round_to(value: float, digits: int) -> float:
    """``value`` rounded half away from zero to ``digits`` decimals (as MATLAB prints), signed zero kept."""
    scale = 10.0**digits
    r = int(abs(value) * scale + 0.5) / scale
    return r if value >= 0 else -r
