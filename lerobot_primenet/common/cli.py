"""Command lines from dataclasses of documented hyper-parameters (CleanRL style)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, fields


def dataclass_parser(cls, description: str | None, required: tuple[str, ...] = ()) -> argparse.ArgumentParser:
    """One ``--kebab-case`` flag per field of ``cls``: dicts as JSON, bools as switches, tuples as lists,
    ``None`` defaults as optional ints."""
    parser = argparse.ArgumentParser(
        description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    defaults = asdict(cls())
    for f in fields(cls):
        value, flag = defaults[f.name], "--" + f.name.replace("_", "-")
        if isinstance(value, dict):
            parser.add_argument(flag, type=json.loads, default=value, help="JSON dict")
        elif isinstance(value, bool):
            parser.add_argument(flag, action="store_true", default=value)
        elif isinstance(value, (tuple, list)):
            parser.add_argument(flag, type=int, nargs="+", default=list(value))
        elif value is None:
            parser.add_argument(flag, type=int, default=None)
        else:
            parser.add_argument(flag, type=type(value), default=value, required=f.name in required)
    return parser


def parse_dataclass(
    cls, description: str | None, argv: list[str] | None = None, required: tuple[str, ...] = ()
):
    namespace = vars(dataclass_parser(cls, description, required).parse_args(argv))
    return cls(**{k: tuple(v) if isinstance(getattr(cls(), k), tuple) else v for k, v in namespace.items()})
