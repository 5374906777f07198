#!/usr/bin/env bash
# Builds the book into book/book: the crate's figures (`dvrlab figures`), KaTeX's stylesheet
# and fonts from the npm registry (the version the katex crate typesets with), then
# `mdbook build book`. Needs mdbook and mdbook-katex on PATH:
#   cargo install mdbook --locked --version 0.5.3
#   cargo install mdbook-katex --locked --version 0.10.0
#
# `book/build.sh --students` builds the students' book into book/book-students instead: the
# same pages without the appendix "Solutions to the labs" (its line is taken out of
# SUMMARY.md for the build, and put back).
set -euo pipefail
cd "$(dirname "$0")/.."
students=false
[ "${1:-}" = "--students" ] && students=true
KATEX_VERSION=0.16.4
# The figures read the repository's data/ (a binary built elsewhere, as the packaged crate's
# is, would look in its own source tree).
export DVRLAB_DATA="${DVRLAB_DATA:-$(pwd)/data}"
# DVRLAB names an already built binary (CI passes its debug build); else build a release one.
if [ -n "${DVRLAB:-}" ]; then
  "$DVRLAB" figures --out book/src/figures
else
  cargo run --release --quiet -- figures --out book/src/figures
fi
if [ ! -f "book/src/katex/katex-$KATEX_VERSION" ]; then
  tmp="$(mktemp -d)"
  (cd "$tmp" && npm install --silent --no-audit --no-fund "katex@$KATEX_VERSION" >/dev/null)
  rm -rf book/src/katex
  mkdir -p book/src/katex
  cp "$tmp/node_modules/katex/dist/katex.min.css" book/src/katex/
  cp -r "$tmp/node_modules/katex/dist/fonts" book/src/katex/
  touch "book/src/katex/katex-$KATEX_VERSION"
  rm -rf "$tmp"
fi
if $students; then
  summary="$(mktemp)"
  cp book/src/SUMMARY.md "$summary"
  trap 'cp "$summary" book/src/SUMMARY.md' EXIT
  grep -v '(appendix/solutions.md)' "$summary" > book/src/SUMMARY.md
  mdbook build book --dest-dir book/book-students
  cp "$summary" book/src/SUMMARY.md
  echo "book: $(pwd)/book/book-students/index.html"
else
  mdbook build book
  echo "book: $(pwd)/book/book/index.html"
fi
