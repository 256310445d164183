"""Perception: detections from images, occupancy and terrain maps from LiDAR, and 3D object
instances fused from masks, LiDAR points and the pose. Agent-side: it sees observations only."""
