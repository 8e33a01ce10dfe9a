#!/bin/sh
# Browser check of the gtd-render HTML viewer in headless Chromium (see tests/browser.rs).
# Usage: crates/render/tests/browser_check.sh   (CHROMIUM=/path/to/chromium to override)
set -eu
cd "$(dirname "$0")/../../.."
command -v "${CHROMIUM:-chromium}" >/dev/null || { echo "chromium not found (apt-get install -y chromium)" >&2; exit 1; }
exec cargo test -p gtd-render --test browser -- --ignored --nocapture
