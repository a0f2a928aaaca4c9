"""``autoseg-sim config``: print the run configuration, its defaults or its reference.

``autoseg-sim config --defaults`` prints every table and key with its
default, unit and meaning as a TOML file that loads back unchanged (keys
computed at run time, such as the pass spacing, are commented out with how
they are computed); ``autoseg-sim config SCENE_OR_MESH [--config FILE]``
prints the configuration a run of that scene would use (the scene's tables
overlaid by FILE); ``--markdown`` prints the reference of every key
(docs/configuration.md is this output).
"""
from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "config",
        help="print the run configuration (--defaults: every key with its default and meaning)",
        description="Print the configuration of a run as TOML: the defaults (--defaults), or what a run of "
                    "SCENE_OR_MESH with --config FILE would use. Every key comes with its unit, allowed values "
                    "and meaning; the output loads back as a --config file.",
    )
    p.add_argument("source", metavar="SCENE_OR_MESH", nargs="?", default=None,
                   help="built-in scene, scene .toml file or mesh file whose configuration to print")
    p.add_argument("--config", default=None, metavar="FILE", help="TOML file of tables overriding the scene's")
    p.add_argument("--resolution", type=float, default=None, metavar="R", help="target edge length in metres")
    p.add_argument("--units", default=None, metavar="U", help="units of a mesh file: m, cm, mm, in, ft")
    p.add_argument("--defaults", action="store_true", help="print the built-in defaults of every table and key")
    p.add_argument("--markdown", action="store_true", help="print the reference of every key as Markdown")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..errors import InputError
    from ..run_config import RunConfig, defaults_toml, reference_markdown

    if args.markdown:
        print(reference_markdown(), end="")
        return 0
    if args.defaults:
        if args.source or args.config:
            raise InputError("--defaults prints the built-in defaults: give no SCENE_OR_MESH or --config with it")
        print(defaults_toml(RunConfig()), end="")
        return 0
    if args.source is None:
        raise InputError("give SCENE_OR_MESH (the scene whose configuration to print) or --defaults")
    from ..job import load_job

    job = load_job(args.source, resolution=args.resolution, units=args.units, config_path=args.config)
    print(defaults_toml(job.config), end="")
    return 0
