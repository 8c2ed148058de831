#!/usr/bin/env bash
# Opens a `distinct gallery` page in headless Chromium and prints what the page reports about
# its images ("gallery-status: ok N images" or "gallery-status: missing ..."): the page checks
# on load that every <img> decoded and records it in the body's data-gallery-status attribute,
# out of a reader's sight (the check fails if the words "gallery-status" show on the page). With --remove-one, a copy of the gallery loses one image
# first (the test that the check can fail).
#   gallery_check.sh GALLERY_DIR [--remove-one]
set -euo pipefail
dir=$1
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "gallery_check: no chromium (bash .ci/install-deps installs it)"
  exit 1
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [ "${2:-}" = "--remove-one" ]; then
  cp -r "$dir"/. "$work/gallery"
  rm "$(ls "$work"/gallery/img/*.png | head -1)"
  dir=$work/gallery
fi
"$browser" --headless --no-sandbox --disable-gpu --user-data-dir="$work/profile" --virtual-time-budget=30000 \
  --dump-dom "file://$(realpath "$dir")/index.html" 2>/dev/null >"$work/dom.html"
if perl -0pe 's/<script.*?<\/script>//gs; s/<[^>]*>//g' "$work/dom.html" | grep -q 'gallery-status'; then
  echo "gallery_check: the page shows its test hook to readers"
  exit 1
fi
grep -o 'data-gallery-status="[^"]*"' "$work/dom.html" | sed 's/data-gallery-status="\(.*\)"/gallery-status: \1/'
grep -o '<p id="gallery-missing">[^<]*' "$work/dom.html" | sed 's/.*>/shown to the reader: /' || true
