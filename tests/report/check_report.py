"""The report as a reader sees it: render a `skidlab report` HTML file in headless Chromium
(network off) to a PNG screenshot and a PDF, and check that

- the page loads with no console message and no failed request (a self-contained page has
  neither: no scripts, nothing fetched);
- every figure is present and non-empty (each inline SVG has a size and drawn elements);
- the screenshot shows the page (enough non-background pixels), and the PDF was written;
- the report's statistics table equals `skidlab summarize DIR --format csv`, cell for cell;
- the PDF holds every cell of the summary table (a table cut at the page's edge loses its
  right-hand columns from the print).

Usage: check_report.py SKIDLAB REPORT.html SWEEP_DIR [--expect-figures N]
       check_report.py --self-test SKIDLAB   (a page with a fetch and a console error must fail)
Standard library, Debian's chromium (`apt-get install -y chromium`) and, for the PDF's text,
PyMuPDF (analysis/requirements-checks.txt)."""
import csv
import html.parser
import io
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or "chromium"
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # Network off: every request goes to a dead proxy, so any fetch would fail (and be seen).
    "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>",
    "--enable-logging=stderr", "--v=0",
]


# Chromium's own services, which it calls whatever the page does (update checks, time, sign-in).
BROWSER_HOSTS = ("google.com", "googleapis.com", "gstatic.com", "chromium.org")


def chromium(page, out_flag, work):
    """Render; returns the exit code, the log, and every http(s) URL the page asked for (from
    Chromium's net log, the browser's own services aside): each one failed, the network
    being off."""
    profile = tempfile.mkdtemp(dir=work)
    netlog = os.path.join(profile, "net.json")
    r = subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--log-net-log={netlog}",
         "--window-size=1280,2400", out_flag, "file://" + os.path.abspath(page)],
        capture_output=True, text=True, timeout=180)
    urls = set()
    if os.path.exists(netlog):
        import re
        for u in re.findall(r'"url":"(https?://[^"/]+)[^"]*"', open(netlog, errors="replace").read()):
            host = u.split("://", 1)[1]
            if not any(host == h or host.endswith("." + h) for h in BROWSER_HOSTS):
                urls.add(u)
    return r.returncode, r.stderr, sorted(urls)


def page_problems(log):
    """Console messages and failed requests in Chromium's log (its own D-Bus noise aside)."""
    bad = []
    for line in log.splitlines():
        if "CONSOLE" in line or "net::ERR_" in line or "Failed to load resource" in line:
            bad.append(line.strip())
    return bad


class Figures(html.parser.HTMLParser):
    """Inline SVGs with their size and drawn elements; the CSV-numbers table."""

    def __init__(self):
        super().__init__()
        self.svgs, self.depth, self.tables = [], 0, {}
        self.table, self.row, self.cell = None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "svg":
            self.svgs.append({"w": float(a.get("width", 0)), "h": float(a.get("height", 0)), "drawn": 0, "text": 0})
            self.depth += 1
        elif self.depth and tag in ("path", "polyline", "polygon", "rect", "circle", "line"):
            self.svgs[-1]["drawn"] += 1
        elif self.depth and tag == "text":
            self.svgs[-1]["text"] += 1
        elif tag == "table":
            self.table = a.get("class", "")
            self.tables[self.table] = []
        elif tag == "tr" and self.table is not None:
            self.row = []
        elif tag in ("td", "th") and self.row is not None:
            self.cell = ""

    def handle_endtag(self, tag):
        if tag == "svg":
            self.depth -= 1
        elif tag in ("td", "th") and self.cell is not None:
            self.row.append(self.cell)
            self.cell = None
        elif tag == "tr" and self.row is not None:
            self.tables[self.table].append(self.row)
            self.row = None
        elif tag == "table":
            self.table = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell += data


def png_ink(path):
    """Fraction of pixels that are not the page's white background (8-bit RGB/RGBA PNG)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, color = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and color in (2, 6), f"PNG depth {depth} colour type {color}"
            bpp = 3 if color == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    prev, ink, total = bytearray(stride), 0, 0
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        for x in range(0, stride, bpp * 4):  # every 4th pixel is plenty
            total += 1
            if min(line[x:x + 3]) < 245:
                ink += 1
        prev = line
    return ink / max(total, 1)


def pdf_missing_cells(pdf, rows):
    """The cells of `rows` with a word the PDF's text lacks (brackets and commas aside)."""
    import pymupdf
    strip = lambda t: t.strip("[](),")
    words = set()
    for p in pymupdf.open(pdf):
        words.update(strip(t) for t in p.get_text().split())
    return [c for row in rows for c in row if any(strip(t) and strip(t) not in words for t in c.split())]


def check(skidlab, page, sweep, expect_figures):
    work = tempfile.mkdtemp()
    problems = []
    shot, pdf = os.path.join(work, "report.png"), os.path.join(work, "report.pdf")
    rc, log, urls = chromium(page, f"--screenshot={shot}", work)
    problems += [f"page: {p}" for p in page_problems(log)]
    problems += [f"failed request: {u}" for u in urls]
    if rc != 0 or not os.path.exists(shot):
        problems.append(f"no screenshot (exit {rc})")
    rc, log2, _ = chromium(page, f"--print-to-pdf={pdf}", work)
    problems += [f"pdf: {p}" for p in page_problems(log2)]
    if rc != 0 or not os.path.exists(pdf) or open(pdf, "rb").read(4) != b"%PDF" or os.path.getsize(pdf) < 10_000:
        problems.append(f"no PDF worth the name (exit {rc})")
    f = Figures()
    f.feed(open(page, encoding="utf-8").read())
    if len(f.svgs) < expect_figures:
        problems.append(f"{len(f.svgs)} figures, expected at least {expect_figures}")
    for i, s in enumerate(f.svgs):
        if not (s["w"] > 100 and s["h"] > 100 and s["drawn"] > 10 and s["text"] > 5):
            problems.append(f"figure {i} is empty or tiny: {s}")
    if os.path.exists(shot):
        ink = png_ink(shot)
        if ink < 0.03:
            problems.append(f"the screenshot is nearly blank ({100 * ink:.1f} % ink)")
        print(f"screenshot: {100 * ink:.1f} % of pixels drawn")
    if os.path.exists(pdf) and f.tables.get("summary"):
        missing = pdf_missing_cells(pdf, f.tables["summary"])
        if missing:
            problems.append(f"the PDF lacks {len(missing)} cell(s) of the summary table (cut at the page edge?), "
                            f"first {missing[:3]}")
        else:
            print(f"pdf: every cell of the summary table ({len(f.tables['summary'])} rows) is printed")
    if sweep:
        want = list(csv.reader(io.StringIO(subprocess.run(
            [skidlab, "summarize", sweep, "--format", "csv"], capture_output=True, text=True, check=True).stdout)))
        got = f.tables.get("summary-csv", [])
        # The CSV writes empty cells where the table shows "" (NaN): compare as text.
        if got != want:
            diff = next((i for i, (a, b) in enumerate(zip(got, want)) if a != b), min(len(got), len(want)))
            problems.append(f"the report's numbers differ from summarize --format csv at row {diff}: "
                            f"{got[diff] if diff < len(got) else None} vs {want[diff] if diff < len(want) else None}")
        else:
            print(f"tables: {len(got) - 1} rows × {len(want[0])} columns equal summarize --format csv")
    shutil.rmtree(work, ignore_errors=True)
    print(f"figures: {len(f.svgs)} inline SVGs, each with size, drawn elements and text")
    return problems


def main():
    if sys.argv[1] == "--self-test":
        # A page that fetches and logs must be caught, or the checks above prove nothing.
        work = tempfile.mkdtemp()
        bad = os.path.join(work, "bad.html")
        open(bad, "w").write('<!DOCTYPE html><html><body><img src="http://example.invalid/x.png">'
                             '<script>console.error("broken")</script><p>x</p></body></html>')
        p = check(sys.argv[2], bad, None, 1)
        ok = any("CONSOLE" in x for x in p) and any("failed request: http://example.invalid" in x for x in p) \
            and any("figures" in x for x in p)
        print("self-test:", "the bad page is caught" if ok else f"NOT CAUGHT: {p}")
        sys.exit(0 if ok else 1)
    skidlab, page, sweep = sys.argv[1:4]
    expect = int(sys.argv[sys.argv.index("--expect-figures") + 1]) if "--expect-figures" in sys.argv else 1
    p = check(skidlab, page, sweep, expect)
    for x in p:
        print("FAIL:", x)
    if not p:
        print("report check: passed")
    sys.exit(1 if p else 0)


if __name__ == "__main__":
    main()
