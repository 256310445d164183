"""Fast DDS set up for megabyte messages on one machine.

A panorama with its depth and instance ids is about 5 MB a second. Over Fast DDS's default
transports (a small shared-memory segment, then UDP fragments) most of those messages are
lost or late on loopback; with a shared-memory segment that holds them they arrive whole
and at once. The nodes use this profile unless the user has chosen a Fast DDS profile of
their own (``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE``) or
another middleware (``RMW_IMPLEMENTATION``). UDP stays on for other machines.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>sysnav_shm</transport_id>
      <type>SHM</type>
      <segment_size>67108864</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>sysnav_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="sysnav" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>sysnav_shm</transport_id>
        <transport_id>sysnav_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""
_KEYS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def configure_transport() -> Path | None:
    """Point Fast DDS at the large-message profile (before ``rclpy.init``); the profile's
    path, or None where the user's own choice stands."""
    if any(os.environ.get(k) for k in _KEYS) or \
            os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return None
    path = Path(tempfile.gettempdir()) / "sysnav-fastdds-large-data.xml"
    if not path.is_file() or path.read_text() != PROFILE:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(PROFILE)
        tmp.replace(path)
    os.environ[_KEYS[0]] = str(path)
    return path
