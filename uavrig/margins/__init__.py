"""Stability margins before flying: a design's loop broken at the plant input, each motor and both at
once, with the gain, phase, disk and delay margins (``uavrig analyze --margins``, docs/robust.md).

- ``loop``: a design's linear law about hover (:class:`FeedbackLaw`), the rig's hover model with its
  latency, the loop, its frequency response and a SISO loop's margins, the closed loop's eigenvalues;
- ``analysis``: the margins per loop of a design flying a rig; the NMPC's hover gain;
- ``designs``: each controller family's law (the linear designs' own, the NMPC's from its settings).
"""

from uavrig import lazy_exports

#: Public names, by the module that defines them (imported on first use).
EXPORTS: dict[str, tuple[str, ...]] = {
    ".loop": (
        "FeedbackLaw", "plant_model", "loop_system", "closed_loop_radius", "perturbed_stable", "frequency_grid",
        "siso_response", "loop_margins"
    ),
    ".analysis": (
        "LOOPS", "MARGIN_KEYS", "DELAY_SEARCH_MAX", "margins", "simultaneous_margins", "nmpc_hover_gain",
        "state_feedback_law"
    ),
    ".designs": ("nmpc_feedback_law", "feedback_law"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, EXPORTS)
