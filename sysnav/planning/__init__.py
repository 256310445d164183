"""Mid level: room-based navigation. TARE-style coverage exploration inside a room, the
cross-room policy (early stop, room query) driven by the reasoner, and target approach."""
