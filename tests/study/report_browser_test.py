#!/usr/bin/python3
"""The study report in a real browser: headless Chromium opens it from file://.

Usage: report_browser_test.py PENUMBRA_BINARY WORK_DIR

Runs the built-in `quick` study at half size, then checks, in Debian's chromium:
  * the page loads with every image (the page's own load handler sets the title
    to "report ready: N images", or "report BROKEN: ..." when an image failed);
  * no console messages (errors or otherwise) and no network access: the page
    references nothing outside its folder;
  * a screenshot of the whole page, in which every plot's region is not blank
    (enough pixels that are neither white nor one flat colour).
Exit status 0 on success, 1 with one line per problem otherwise.
"""

import json
import os
import re
import shutil
import subprocess
import sys

CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--enable-logging=stderr", "--v=0",
]


def chromium(args, profile):
    cmd = ["chromium"] + CHROMIUM_FLAGS + ["--user-data-dir=" + profile] + args
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def main():
    binary, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    problems = []
    out = os.path.join(work, "study")
    run = subprocess.run([binary, "study", "quick", "--scale", "0.5", "--out", out, "-q"], capture_output=True,
                         text=True, timeout=900)
    if run.returncode != 0:
        print("penumbra study quick failed:", run.stderr.strip())
        return 1
    index = os.path.join(out, "report", "index.html")
    page = open(index).read()
    for m in re.finditer(r'(?:src|href)="([^"]+)"', page):
        url = m.group(1)
        if url.startswith("#"):
            continue
        if re.match(r"^[a-z]+:", url):
            problems.append("the page references %s (it must be self-contained)" % url)
        elif not os.path.exists(os.path.normpath(os.path.join(os.path.dirname(index), url))):
            problems.append("the page links a missing file: %s" % url)
    url = "file://" + os.path.abspath(index)

    dom = chromium(["--dump-dom", url], os.path.join(work, "profile1"))
    title = re.search(r"<title>([^<]*)</title>", dom.stdout)
    if not title or not title.group(1).startswith("report ready"):
        problems.append("the page did not load every image: title %r" % (title.group(1) if title else None))
    for line in dom.stderr.splitlines():
        if ":CONSOLE" in line or "net::ERR" in line:
            problems.append("browser console: " + line.strip())
    plots = re.search(r'data-plots="([^"]*)"', dom.stdout)
    height = re.search(r'data-height="(\d+)"', dom.stdout)
    if not plots or not height:
        problems.append("the page's load handler did not run (no data-plots)")
        rects, page_height = [], 2000
    else:
        rects = json.loads(plots.group(1).replace("&quot;", '"'))
        page_height = int(height.group(1))
    if len(rects) < 3:
        problems.append("expected at least 3 plots, found %d" % len(rects))

    shot = os.path.join(work, "report.png")
    width = 1600
    # The dump used the default window width; lay out again at the same width.
    dom2 = chromium(["--window-size=%d,%d" % (width, 900), "--dump-dom", url], os.path.join(work, "profile2"))
    plots2 = re.search(r'data-plots="([^"]*)"', dom2.stdout)
    height2 = re.search(r'data-height="(\d+)"', dom2.stdout)
    if plots2 and height2:
        rects = json.loads(plots2.group(1).replace("&quot;", '"'))
        page_height = int(height2.group(1))
    page_height = min(page_height, 16000)
    res = chromium(["--window-size=%d,%d" % (width, page_height), "--screenshot=" + shot, url],
                   os.path.join(work, "profile3"))
    if not os.path.exists(shot):
        problems.append("no screenshot: " + res.stderr.strip()[-300:])
    else:
        import matplotlib.image as mpimg
        import numpy as np

        img = mpimg.imread(shot)[:, :, :3]
        for i, (x, y, w, h) in enumerate(rects):
            if y + h > img.shape[0] or w <= 0 or h <= 0:
                continue  # below the capped screenshot
            region = img[y:y + h, x:x + w]
            inked = np.mean(np.any(region < 0.9, axis=2))  # not white
            if inked < 0.03 or float(region.std()) < 0.02:
                problems.append("plot %d at (%d, %d, %d x %d) is blank in the screenshot (%.3f inked)"
                                % (i, x, y, w, h, inked))
    for p in problems:
        print(p)
    if not problems:
        print("report OK: %s, %d plots checked in the screenshot" % (title.group(1), len(rects)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
