# A square in the x-y plane through timed waypoints: the reference moves in straight lines from
# one corner to the next (reaching each at its t) and holds the last one.
name: square
description: "timed waypoints around a 0.4 m square in the x-y plane, 24 s"
duration: 24.0
reference:
  waypoints:
    - {t: 4.0, x: 0.4, y: 0.0}
    - {t: 8.0, x: 0.4, y: 0.4}
    - {t: 12.0, x: 0.0, y: 0.4}
    - {t: 16.0, x: 0.0, y: 0.0}
seed: 0
