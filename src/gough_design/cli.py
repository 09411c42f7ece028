"""The command-line interface (placeholder: being built)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print("gough-design: CLI not built yet", file=sys.stderr)
    return 2
