"""Writing a benchmark's JSON: strict JSON (NaN and infinities as null), the folder made if need be."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from gcs.jsonsafe import finite


def write_json(path: Path, result: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(finite(result), indent=2) + "\n")
