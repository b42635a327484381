"""What ``groupps plot`` and ``groupps compare`` must do on any folder the project writes."""

import json
import struct

from groupps.cli import main


def png_size(path):
    """(width, height) in pixels from a PNG file's header."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def plot_and_compare(folder, tmp_path, capsys, tasks):
    """Draw and compare ``folder``: the figure has one panel per task (150 dpi, 3 + 5 inches wide per
    panel, 4.5 high), and the table one row per method and task, the tasks ``tasks``."""
    figure = tmp_path / "curves.png"
    assert main(["plot", str(folder), "--out", str(figure)]) == 0
    assert png_size(figure) == (int(150 * (3 + 5 * len(tasks))), int(150 * 4.5))
    capsys.readouterr()
    assert main(["compare", str(folder), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert list(dict.fromkeys(r["task"] for r in rows)) == list(tasks)
    return rows
