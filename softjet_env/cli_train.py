"""Sub-commands of `softjet` (placeholder: filled in by its issue)."""

from __future__ import annotations


def register_commands(subparsers) -> None:
    """Add this module's sub-commands to the `softjet` parser."""
