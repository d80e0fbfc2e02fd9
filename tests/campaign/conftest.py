from __future__ import annotations

import json

import pytest

from tests.campaign.helpers import write_campaign
from uavtp.cli import main


@pytest.fixture(scope="session")
def serial(tmp_path_factory):
    """The tiny campaign (8 cells) run serially: (exit status, DIR, the --json object)."""
    d = tmp_path_factory.mktemp("serial")
    path = write_campaign(d)
    out = d / "out"
    rc = main(["campaign", str(path), "--out", str(out), "--json", str(d / "c.json"), "-q"])
    return rc, out, json.loads((d / "c.json").read_text())
