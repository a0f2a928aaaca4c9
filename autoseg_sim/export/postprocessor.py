"""The post-processor interface: one class per robot-program format, registered by name.

A post-processor has a ``name`` (the ``--format`` value), a file ``suffix`` and one method,
``write(program, path, context)``, which writes one robot's program to ``path`` (atomically, through
``atomic_io``).  ``context`` carries what is not in the program: the run folder's name, the
nominal speed and flow, the decimation tolerance.  Another vendor's format is one module under
``export/formats`` with a subclass listed in ``FORMATS``.

Example
-------
>>> sorted(FORMATS)
['joint-trajectory', 'joints-csv', 'krl', 'rapid', 'tcp-csv']
>>> get_postprocessor("rapid").suffix
'.mod'
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..errors import InputError


@dataclass(frozen=True)
class ExportContext:
    """What a post-processor may need beside the program."""

    program_name: str = "autoseg"
    source: str = ""
    options: Mapping[str, Any] = field(default_factory=dict)


class PostProcessor:
    """Base class: set ``name``, ``suffix`` and ``decimated`` (whether to thin the path first); implement
    ``write``."""

    name: str = ""
    suffix: str = ""
    #: Whether the program is thinned (``export.decimate``) before ``write`` sees it.
    decimated: bool = False

    def write(self, program, path, context: ExportContext) -> None:  # pragma: no cover - interface
        raise NotImplementedError


#: ``--format`` name -> "module:class" under ``autoseg_sim.export.formats``.
FORMATS = {
    "joints-csv": "joints_csv:JointsCsv",
    "joint-trajectory": "joint_trajectory:JointTrajectoryJson",
    "tcp-csv": "tcp_csv:TcpCsv",
    "rapid": "rapid:Rapid",
    "krl": "krl:Krl",
}


def get_postprocessor(name: str) -> PostProcessor:
    """The post-processor registered as ``name`` (``InputError`` naming the known ones)."""
    if name not in FORMATS:
        raise InputError(f"unknown export format '{name}' (known: {', '.join(sorted(FORMATS))})")
    module, cls = FORMATS[name].split(":")
    return getattr(importlib.import_module(f"{__package__}.formats.{module}"), cls)()
