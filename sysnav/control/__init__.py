"""Low level: base autonomy. Waypoints in, velocity commands out: a global path on the robot's
own map, a local planner over precomputed path primitives, a path follower, terrain limits and
one motion module per embodiment (paper Sec. IV-C, after the CMU autonomy stack)."""
