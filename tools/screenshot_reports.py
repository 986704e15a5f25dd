"""Screenshots of crosscheck's HTML reports at 1400 px wide (headless Chromium), and a check of
their layout: what reaches beyond the page, what scrolls inside its box, which figures are
shrunk so far that their text is hard to read.

    python tools/screenshot_reports.py                 # out/report/index.html and every report
    python tools/screenshot_reports.py reports/zhu_liu_2009 out/report/zhu_liu_2009_opening
    python tools/screenshot_reports.py --width 1400 --out out/screenshots

Needs Chromium (Debian: ``apt-get install chromium``; ``--chromium PATH`` for another).  Each
page is written as ``OUT/<name>.png`` (the whole page) and ``OUT/<name>-NN.png`` (tiles one
screen high, to look at), and its findings are printed; ``OUT/layout.json`` holds them all.
The exit status is 1 when a page has an element beyond the page's width, else 0.  Nothing
here is a test: the pages are looked at, the script only finds the candidates.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

#: run in the page after layout: the findings, as JSON in <pre id="layout-check">
CHECK = """
<script>
(() => {
  const width = document.documentElement.clientWidth;
  const describe = (el) => {
    const name = el.tagName.toLowerCase() + (el.id ? '#' + el.id : '')
      + (el.className && typeof el.className === 'string' ? '.' + el.className.split(' ')[0] : '');
    const text = (el.getAttribute('alt') || el.textContent || '').trim().replace(/\\s+/g, ' ');
    return name + ' "' + text.slice(0, 70) + '"';
  };
  const found = [];
  const reported = new Set();  // the outermost element only, not each of its descendants
  for (const el of document.body.querySelectorAll('*')) {
    const r = el.getBoundingClientRect();
    if (r.width === 0) continue;
    const style = getComputedStyle(el);
    if (el.parentElement && reported.has(el.parentElement)) { reported.add(el); continue; }
    if (r.right > width + 1 && !el.closest('.wide, .chart, pre')) {
      reported.add(el);
      found.push({kind: 'beyond the page', element: describe(el), right: Math.round(r.right)});
    } else if (['auto', 'scroll'].includes(style.overflowX)
               && el.scrollWidth > el.clientWidth + 1) {
      found.push({kind: 'scrolls inside its box', element: describe(el),
                  content: el.scrollWidth, box: el.clientWidth});
    }
    if (el.tagName === 'IMG' && el.naturalWidth && r.width < 0.7 * el.naturalWidth) {
      found.push({kind: 'figure shrunk', element: describe(el),
                  scale: Math.round(100 * r.width / el.naturalWidth) / 100});
    }
  }
  const out = document.createElement('pre');
  out.id = 'layout-check';
  out.textContent = JSON.stringify({width, height: document.documentElement.scrollHeight, found});
  document.body.appendChild(out);
})();
</script>
"""


def chromium_path(given: str | None) -> str:
    for name in [given] if given else ["chromium", "chromium-browser", "google-chrome"]:
        path = shutil.which(name) if name else None
        if path:
            return path
    sys.exit("no Chromium found: apt-get install chromium, or give --chromium PATH")


def _chromium(binary: str, *args: str) -> subprocess.CompletedProcess:
    flags = ["--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    flags += ["--force-device-scale-factor=1", "--disable-extensions", "--no-first-run"]
    return subprocess.run(
        [binary, *flags, *args], capture_output=True, text=True, timeout=300, check=False
    )


def layout(binary: str, page: Path, width: int) -> dict:
    """The findings of :data:`CHECK` on a copy of ``page`` (beside it, for its links)."""
    text = page.read_text(encoding="utf-8")
    checked = text.replace("</body>", CHECK + "</body>", 1)
    with tempfile.NamedTemporaryFile(
        "w", suffix=".html", dir=page.parent, prefix=".layout-", delete=False, encoding="utf-8"
    ) as f:
        f.write(checked)
    copy = Path(f.name)
    try:
        done = _chromium(
            binary, f"--window-size={width},1000", "--dump-dom", copy.resolve().as_uri()
        )
    finally:
        copy.unlink()
    match = re.search(r'<pre id="layout-check">(.*?)</pre>', done.stdout, re.S)
    if not match:
        raise RuntimeError(f"{page}: no layout result from chromium: {done.stderr[-500:]}")
    import html

    return json.loads(html.unescape(match.group(1)))


def screenshot(binary: str, page: Path, png: Path, width: int, height: int) -> list[Path]:
    """The whole page as ``png``, and tiles of it one screen (width × 0.6·width) high."""
    from PIL import Image

    _chromium(
        binary, f"--window-size={width},{height}", f"--screenshot={png}", page.resolve().as_uri()
    )
    tiles = []
    with Image.open(png) as image:
        step = int(width * 0.6)
        for i, top in enumerate(range(0, image.height, step), start=1):
            tile = png.with_name(f"{png.stem}-{i:02d}.png")
            image.crop((0, top, width, min(top + step, image.height))).save(tile)
            tiles.append(tile)
    return tiles


def pages(given: list[str]) -> list[Path]:
    """The pages to look at: a directory gives its index.html and those of the reports in
    it (a report index's directory); default: out/report."""
    out = []
    for g in given or [str(Path("out") / "report")]:
        p = Path(g)
        if p.is_dir():
            out += [q for q in [p / "index.html"] if q.is_file()]
            out += sorted(p.glob("*/index.html"))
        else:
            out.append(p)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pages", nargs="*", help="report directories or HTML files")
    parser.add_argument("--out", default="out/screenshots", help="where the PNGs go")
    parser.add_argument("--width", type=int, default=1400, help="window width, px")
    parser.add_argument("--chromium", default=None, help="the Chromium binary")
    args = parser.parse_args(argv)
    binary = chromium_path(args.chromium)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    found_all, beyond = {}, False
    for page in pages(args.pages):
        if not page.is_file():
            print(f"{page}: not found", file=sys.stderr)
            continue
        name = page.parent.name if page.name == "index.html" else page.stem
        if not (page.parent / "manifest.json").is_file():  # a report index, not a report
            name = f"{name}-index"
        result = layout(binary, page, args.width)
        height = min(result["height"] + 20, 32000)
        tiles = screenshot(binary, page, out / f"{name}.png", args.width, height)
        found_all[name] = result
        print(f"{page}: {result['height']} px high, {len(tiles)} tiles in {out}/{name}-NN.png")
        for f in result["found"]:
            detail = {k: v for k, v in f.items() if k not in ("kind", "element")}
            print(f"  {f['kind']}: {f['element']} {detail}")
            beyond |= f["kind"] == "beyond the page"
        if not result["found"]:
            print("  nothing beyond the page, no box that scrolls, no shrunk figure")
    (out / "layout.json").write_text(json.dumps(found_all, indent=2, ensure_ascii=False) + "\n")
    return 1 if beyond else 0


if __name__ == "__main__":
    sys.exit(main())
