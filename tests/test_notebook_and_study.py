"""The quickstart notebook executes end to end; the gain-sweep study runs and writes its outputs."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_quickstart_notebook_executes(tmp_path):
    import jupytext
    import nbclient

    nb = jupytext.read(ROOT / "notebooks" / "01_quickstart.py")
    client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "solver ok: True" in text
    assert "RMS pointing error" in text


def test_gain_sweep_study(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "studies" / "gain_sweep.py"), "--t-end", "4", "--n", "3",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "gain_sweep.png").stat().st_size > 1000
