"""SysNav: multi-level, room-based object navigation (high: scene graph and reasoning,
mid: room-based planning, low: base autonomy) with an embedded simulator."""

__version__ = "0.1.0"
