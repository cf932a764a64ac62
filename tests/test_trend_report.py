"""The trend figures and the self-contained HTML report, checked in a real headless browser (Debian's
chromium + chromedriver through selenium): no console errors, every image decodes."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from _drive_logs import make_drive
from click.testing import CliRunner

from trctl.analysis.report import trend_report
from trctl.analysis.trend import trend
from trctl.analysis.trend_figures import FIGURES, write_figures
from trctl.cli import main
from trctl.io.logs import write_table

CHROMIUM = "/usr/bin/chromium"
IN_CI = bool(os.environ.get("CI") or os.environ.get("TRCTL_CI"))


def _drives(tmp_path: Path) -> tuple[Path, Path]:
    rng = np.random.default_rng(2)
    out = []
    for name, level, act in (("before", 0.4, False), ("after", 0.33, True)):
        d = tmp_path / name
        d.mkdir()
        for i in range(3):
            c = make_drive(rng, [(30, "fwd", act), (10, "tip", False), (25, "bwd", act)], level)
            n = c["time"].size
            c["sim_x"] = np.cumsum(rng.uniform(0, 0.01, n))
            c["sim_y"] = rng.normal(0, 0.001, n).cumsum()
            c["sim_z"] = -np.linspace(0, 0.2, n)
            c["step_delta_heading"] = np.where(c["step_id"] >= 0, np.radians(3.5), np.nan)
            write_table(d / f"d{i}.parquet", c)
        out.append(d)
    return out[0], out[1]


def test_figures_are_png_and_report_is_self_contained(tmp_path: Path) -> None:
    b, a = _drives(tmp_path)
    res = trend([str(b)], [str(a)])
    figs = write_figures(res, tmp_path / "figs")
    assert set(figs) == set(FIGURES)
    for name, png in figs.items():
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert (tmp_path / "figs" / f"{name}.png").read_bytes() == png
    page = trend_report(res, figs)
    assert page.count("<img ") == len(FIGURES)
    assert "<script" not in page and "<link" not in page
    assert not re.search(r"(src|href)\s*=\s*['\"]?(https?:)?//", page)
    assert "does not name its test" in page


def test_report_escapes_file_names(tmp_path: Path) -> None:
    b, a = _drives(tmp_path)
    (b / "<b>bad&.parquet").write_bytes(b"junk")
    page = trend_report(trend([str(b)], [str(a)]), {})
    assert "<b>bad&" not in page and "&lt;b&gt;bad&amp;.parquet" in page


@pytest.mark.skipif(not Path(CHROMIUM).exists() and not IN_CI, reason="no /usr/bin/chromium (outside CI)")
def test_report_in_headless_chromium(tmp_path: Path) -> None:
    if not IN_CI:
        pytest.importorskip("selenium")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    b, a = _drives(tmp_path)
    page = tmp_path / "report.html"
    r = CliRunner().invoke(main, ["trend", str(b), "--vs", str(a), "--report", str(page), "--quiet"])
    assert r.exit_code == 0, r.output
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-extensions", "--no-first-run",
                f"--user-data-dir={tmp_path / 'profile'}"):  # fmt: skip
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver_path = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    drv = webdriver.Chrome(options=opts, service=Service(executable_path=driver_path))
    try:
        drv.set_page_load_timeout(60)
        drv.get(page.as_uri())
        assert drv.title.startswith("trctl trend")
        imgs = drv.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight]);"
        )
        assert len(imgs) == len(FIGURES)
        for complete, w, h in imgs:
            assert complete and w > 0 and h > 0
        errors = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
        assert not errors, errors
        text = drv.find_element("tag name", "body").text
        assert "Table 3" in text and "Skipped and why" in text
    finally:
        drv.quit()
