"""``--connect``: every run streams its samples to the viewer while it runs, then the file.

A ``rerun --save`` process stands in for the viewer: it listens on a gRPC port and writes
whatever it receives to an ``.rrd``, which is then read back.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rerun as rr

from arm_clac import cli
from arm_clac.commands.live import free_port
from arm_clac.recorder.blueprint import entity_name

RERUN = Path(sys.executable).parent / "rerun"
EXTERNAL = "arm_clac.env.external:ZeroTorque"


@pytest.mark.skipif(not RERUN.is_file(), reason="no rerun CLI beside the interpreter")
@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # a saved stream has none
def test_connect_streams_every_sample_while_running_then_the_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    port, received = free_port(), tmp_path / "received.rrd"
    viewer = subprocess.Popen(
        [str(RERUN), "--port", str(port), "--save", str(received)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        time.sleep(2.0)  # the server is listening
        out = tmp_path / "out"
        status = cli.main(
            ["case-a", "--duration", "0.5", "--variants", f"uniform,spectral,{EXTERNAL}", "--quiet",
             "--connect", f"rerun+http://127.0.0.1:{port}/proxy", "--out", str(out)]
        )  # fmt: skip
        assert status == 0, capsys.readouterr().err
        time.sleep(2.0)  # let the server write what it received
    finally:
        os.killpg(viewer.pid, signal.SIGINT)
        viewer.wait(timeout=10)
    written = rr.chunk.RrdReader(out / "case_a.rrd").recordings()[0].recording_id
    reader = rr.chunk.RrdReader(received)
    stores = {s.recording_id: s for s in reader.recordings()}
    assert written in stores and len(stores) == 2  # the live one and the finished file
    (live,) = (s for rid, s in stores.items() if rid != written)
    rows: dict[str, int] = {}
    batches: dict[str, int] = {}
    for chunk in reader.stream(store=live):
        if not chunk.is_static:
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
            batches[chunk.entity_path] = batches.get(chunk.entity_path, 0) + 1
    for run in ("uniform", "spectral", entity_name(EXTERNAL)):  # an external controller too
        for signal_name in ("q", "theta_hat", "eigenvalues", "param_error"):
            assert rows[f"/{run}/{signal_name}"] == 501  # every sample, once
    assert not any("/overview/" in path for path in rows)  # the layout's lines come after
    assert batches["/spectral/q"] > 10  # sent in batches as the run advanced, not at its end
