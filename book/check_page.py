#!/usr/bin/env python3
"""Checks one book page as headless Chromium built it (its DOM on stdin): every formula was
typeset by KaTeX (KaTeX spans present, no raw TeX delimiters left in the text outside code),
and every image the page shows exists beside it. Usage: check_page.py PAGE.html < DOM"""
import html.parser
import os
import sys

page = sys.argv[1]
min_formulas = int(sys.argv[2]) if len(sys.argv) > 2 else 1


class Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.skip = 0  # depth inside code, pre, script, style and KaTeX's TeX annotations
        self.text = []
        self.formulas = 0
        self.images = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("code", "pre", "script", "style", "annotation"):
            self.skip += 1
        if tag == "span" and "katex" in (a.get("class") or "").split():
            self.formulas += 1
        if tag == "img":
            self.images.append(a.get("src", ""))

    def handle_endtag(self, tag):
        if tag in ("code", "pre", "script", "style", "annotation") and self.skip:
            self.skip -= 1

    def handle_data(self, data):
        if not self.skip:
            self.text.append(data)


p = Page()
p.feed(sys.stdin.read())
text = "".join(p.text)
problems = []
for delimiter in ("$", "\\(", "\\[", "\\frac", "\\int"):
    if delimiter in text:
        at = text.index(delimiter)
        problems.append(f"raw TeX {delimiter!r} in the text: ...{text[max(0, at - 40):at + 40]!r}...")
if p.formulas < min_formulas:
    problems.append(f"{p.formulas} typeset formulas, expected at least {min_formulas}")
for src in p.images:
    path = os.path.join(os.path.dirname(page), src)
    if not os.path.isfile(path):
        problems.append(f"image {src} is missing")
if not p.images:
    problems.append("no images")
for problem in problems:
    print(f"{page}: {problem}")
print(f"{page}: {p.formulas} formulas, {len(p.images)} images")
sys.exit(1 if problems else 0)
