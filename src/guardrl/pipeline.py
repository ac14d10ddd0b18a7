"""Glue for the workflow's thin scripts: logging to the rule's log file, config from params."""

from __future__ import annotations

import logging
import sys
from typing import Any

from guardrl.config import Config, from_dict

__all__ = ["config_from_params", "setup_logging"]


def setup_logging(log_file: str | None, threads: int = 1) -> None:
    """Send guardrl's (and warnings') logging to the rule's log file; cap torch's threads.

    Each job gets one core (``threads: 1`` in the rules), so torch must not use more.
    """
    import torch

    torch.set_num_threads(threads)
    handler: logging.Handler = logging.FileHandler(log_file, mode="w") if log_file else logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(logging.INFO)
    logging.captureWarnings(True)


def config_from_params(sections: dict[str, Any]) -> Config:
    """The sections a rule gets as params (the whole config was checked when the DAG was parsed)."""
    return from_dict(sections, source="workflow params", check=False)
