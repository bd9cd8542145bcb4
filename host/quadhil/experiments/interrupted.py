"""The manifest of an experiment a signal stopped: interrupted, with each run as its own record
says (completed, interrupted in flight, or never started)."""

from __future__ import annotations

import json
from pathlib import Path

from quadhil import files


def run_status(log_path) -> str:
    sidecar = Path(log_path).with_suffix(".json")
    try:
        return json.loads(sidecar.read_text()).get("status", "unknown")
    except FileNotFoundError:
        return "not started"
    except (OSError, ValueError):
        return "unknown"


def write(manifest: Path, stopped: KeyboardInterrupt, tasks, **fields) -> None:
    """manifest (e.g. sweep.json) as interrupted by `stopped`, listing every task's run."""
    doc = {**fields, "status": "interrupted", "reason": str(stopped) or "SIGINT",
           "runs": [{"name": t.name, "log": Path(t.log_path).name,
                     "status": run_status(t.log_path)} for t in tasks]}
    manifest.parent.mkdir(parents=True, exist_ok=True)
    files.write_atomic(manifest, (json.dumps(doc, indent=2, default=str) + "\n").encode())
