"""Open a leaderboard page in headless Chromium (Selenium): for its test and its screenshot.

Needs Debian's ``chromium`` and ``chromium-driver`` (``apt-get install -y chromium
chromium-driver``; ``.ci/run`` installs them) and ``selenium`` (the dev extra). The
browser runs offline: no network, no first-run, sync or update traffic, and a fresh
profile in a temporary folder.

Screenshot of a page (docs/figures/report_page.png is made so)::

    python -m rov_gym.eval.browser OUT/index.html docs/figures/report_page.png
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

#: Chromium's flags: headless, as root in a container, offline.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
)


def find_chromium() -> tuple[str, str] | None:
    """``(browser, driver)`` executables found on PATH, or None."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


@contextmanager
def chromium(width: int = 1400, height: int = 1000) -> Iterator[Any]:
    """A Selenium Chrome driver on headless Chromium with a fresh profile; quit on exit."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    found = find_chromium()
    if found is None:
        raise RuntimeError(
            "chromium and chromedriver not found; apt-get install -y chromium chromium-driver"
        )
    profile = tempfile.mkdtemp(prefix="rov-gym-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = found[0]
    for flag in (*FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(found[1]), options=opts)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def screenshot(page: str | Path, png: str | Path, width: int = 1400, height: int = 1800) -> Path:
    """Save a PNG of ``page`` (a local HTML file) as a ``width`` x ``height`` window shows it."""
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    with chromium(width, height) as driver:
        driver.get(Path(page).resolve().as_uri())
        driver.save_screenshot(str(png))
    return png


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rov_gym.eval.browser PAGE PNG``: a screenshot of a page."""
    p = argparse.ArgumentParser(prog="python -m rov_gym.eval.browser", description=main.__doc__)
    p.add_argument("page", type=Path)
    p.add_argument("png", type=Path)
    p.add_argument("--width", type=int, default=1400)
    p.add_argument("--height", type=int, default=1800)
    args = p.parse_args(argv)
    if not args.page.is_file():
        print(f"{p.prog}: error: {args.page} is not a file", file=sys.stderr)
        return 2
    print(f"wrote {screenshot(args.page, args.png, args.width, args.height)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
