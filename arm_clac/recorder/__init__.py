"""Rerun recordings of a comparison: every run of an experiment in one ``.rrd`` file.

This is the only package of arm_clac that imports :mod:`rerun` (its API moves between
releases; this is the one place to adapt): :mod:`~arm_clac.recorder.writer` writes a
recording, :mod:`~arm_clac.recorder.blueprint` builds its viewer layout and
:mod:`~arm_clac.recorder.reader` reads it back.
"""

from arm_clac.recorder.blueprint import build_blueprint, entity_name, entity_names
from arm_clac.recorder.reader import has_blueprint, read_recording
from arm_clac.recorder.writer import ArmGeometry, write_recording

__all__ = [
    "ArmGeometry",
    "build_blueprint",
    "entity_name",
    "entity_names",
    "has_blueprint",
    "read_recording",
    "write_recording",
]
