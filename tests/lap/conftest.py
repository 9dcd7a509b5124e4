"""Shared data of the lap tests: the example tracks and setups, and the GT car's g-g-V."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TRACKS = ROOT / "examples" / "tracks"
SETUPS = ROOT / "examples" / "setups"
