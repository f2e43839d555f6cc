#!/usr/bin/env bash
# Run every fuzz target for a bounded time: `fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]`
# (default 60 s each, all targets). Needs cargo-fuzz; on a stable toolchain it runs with
# RUSTC_BOOTSTRAP=1 (cargo-fuzz uses nightly-only sanitizer flags). The corpora start
# from the repository's fixtures and a few generated images (fuzz/corpus/, not
# committed); a crash leaves its input in fuzz/artifacts/TARGET/ and fails the script.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

secs=${1:-60}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(detect readers cli)
fi
export RUSTC_BOOTSTRAP=1

seed() {
    local t=$1 dir=fuzz/corpus/$1
    mkdir -p "$dir"
    case $t in
    detect)
        # Small images of every decoded format (written by the fuzz crate's own deps
        # would need a build; python3 is on every CI machine of this project).
        python3 - "$dir" <<'PY'
import struct, sys, zlib, os
d = sys.argv[1]
def png(w, h, rows):
    raw = b"".join(b"\0" + bytes(r) for r in rows)
    def chunk(t, b):
        return struct.pack(">I", len(b)) + t + b + struct.pack(">I", zlib.crc32(t + b) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
w = h = 24
rows = [[200 if (x - 12) ** 2 + (y - 12) ** 2 < 16 else 10 for x in range(w)] for y in range(h)]
open(os.path.join(d, "disc.png"), "wb").write(png(w, h, rows))
pgm = b"P5 24 24 255\n" + bytes(v for r in rows for v in r)
open(os.path.join(d, "disc.pgm"), "wb").write(pgm)
PY
        for f in ../shared/realdata/visp-circles/circles-01.jpg; do
            [ -f "$f" ] && cp "$f" "$dir/" || true
        done
        ;;
    readers)
        for f in fixtures/*/*.json; do
            # The first byte picks the reader (see fuzz_targets/readers.rs).
            for k in 0 1 2 3 6; do
                { printf "\\x$(printf %02x $k)"; cat "$f"; } >"$dir/$(basename "$f" .json)-$k"
            done
        done
        ;;
    cli)
        printf 'detect\0--polarity\0dark\0a.png' >"$dir/detect"
        printf 'planar\0calibrate\0--layout\0l.json\0--pose\0-5,690,0.1\0i.png' >"$dir/planar"
        printf 'pdtpm\0dk\0--geometry\0g.json\0--readings\0700,710,720' >"$dir/pdtpm"
        printf 'homography\0--pairs\0p.json\0--method\0harker' >"$dir/homography"
        ;;
    esac
}

status=0
for t in "${targets[@]}"; do
    seed "$t"
    echo "==> fuzz $t for ${secs}s"
    if ! cargo fuzz run -O --sanitizer none "$t" "fuzz/corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
        -print_final_stats=1 2>&1 | tail -n 25; then
        echo "fuzz target $t failed (see fuzz/artifacts/$t/)"
        status=1
    fi
done
exit $status
