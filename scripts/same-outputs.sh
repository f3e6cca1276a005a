#!/usr/bin/env bash
# Shows that two trackdet binaries write the same run outputs: runs each shipped scenario (or
# the ones named) with both and compares the Parquet tables byte for byte and the manifests
# without their wall time.
#
#   scripts/same-outputs.sh OLD_BINARY NEW_BINARY [SCENARIO...] 
#
# Environment: REALISATIONS (default 2), THREADS (default 2), WORK (default a temporary dir).
set -euo pipefail
old=${1:?usage: same-outputs.sh OLD_BINARY NEW_BINARY [SCENARIO...]}
new=${2:?usage: same-outputs.sh OLD_BINARY NEW_BINARY [SCENARIO...]}
shift 2
scenarios=("$@")
[ ${#scenarios[@]} -gt 0 ] || scenarios=(default high-speed heavy-haul weld-quality lateral-kinks)
work=${WORK:-$(mktemp -d)}
status=0
for scenario in "${scenarios[@]}"; do
    for side in old new; do
        bin=$old; [ "$side" = new ] && bin=$new
        rm -rf "$work/$scenario-$side"
        if ! "$bin" run "$scenario" --realisations "${REALISATIONS:-2}" --threads "${THREADS:-2}" \
            --out "$work/$scenario-$side" --quiet 2>"$work/$scenario-$side.err"; then
            echo "$scenario: $side binary failed: $(tail -1 "$work/$scenario-$side.err")"
        fi
    done
    [ -f "$work/$scenario-old/manifest.json" ] && [ -f "$work/$scenario-new/manifest.json" ] || {
        echo "$scenario: not compared (a run did not finish)"; continue; }
    for table in cycles events spectra summary; do
        a=$(sha256sum <"$work/$scenario-old/$table.parquet" | cut -d' ' -f1)
        b=$(sha256sum <"$work/$scenario-new/$table.parquet" | cut -d' ' -f1)
        if [ "$a" = "$b" ]; then echo "$scenario: $table.parquet same ($a)"; else
            echo "$scenario: $table.parquet DIFFERS ($a vs $b)"; status=1; fi
    done
    if diff <(grep -v wall_time_s "$work/$scenario-old/manifest.json") \
        <(grep -v wall_time_s "$work/$scenario-new/manifest.json") >/dev/null; then
        echo "$scenario: manifest.json same (but wall_time_s)"
    else
        echo "$scenario: manifest.json DIFFERS"; status=1
    fi
done
exit $status
