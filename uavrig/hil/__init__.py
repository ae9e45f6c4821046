"""Hardware in the loop: the MuJoCo plant on one side of a UDP link, a controller on the other.

``protocol`` is the wire format (docs/hil.md), ``server`` runs the plant side (``uavrig hil serve``),
``client`` runs a registered controller as the other end (``uavrig hil client``).
"""
