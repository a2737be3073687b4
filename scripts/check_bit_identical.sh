#!/usr/bin/env bash
# Generates configs/quickstart.toml and one campaign per scene family with BINARY into
# OUT/NAME and prints the SHA-256 of every column but wall_time_s
# (scripts/column_digests.py). Run it before and after a refactoring and compare:
#   scripts/check_bit_identical.sh target/release/morphgen out/before > before.json
#   scripts/check_bit_identical.sh target/release/morphgen out/after > after.json
#   cmp before.json after.json
set -euo pipefail
bin="$1"; out="$2"
root="$(cd "$(dirname "$0")/.." && pwd)"
py="${MORPHGEN_PYTHON:-python3}"
dirs=()
for c in quickstart fidelity/lce_beam fidelity/lce_crosslink_beam fidelity/photo_cure fidelity/photo_cantilever fidelity/photo_tension; do
  d="$out/$(echo "$c" | tr / _)"
  rm -rf "$d"
  "$bin" generate "$root/configs/$c.toml" --out "$d" --quiet >/dev/null
  dirs+=("$d")
done
# Paths differ between the two runs; key the digests by campaign name only.
"$py" "$root/scripts/column_digests.py" "${dirs[@]}" | sed "s#\"$out/#\"#"
