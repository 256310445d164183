"""High level, part one: the three-layer scene graph (rooms, viewpoints, objects; five edge
kinds) and the pipeline that builds it online from the robot's map and object instances."""
