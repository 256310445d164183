"""SysNav on ROS 2 (extra ``ros2``): message conversions for the CMU autonomy stack's
topics. Nothing else in SysNav imports this package, so ``import sysnav`` works without
ROS 2."""
