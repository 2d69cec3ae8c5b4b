#!/bin/bash
# The 20-cycle shifts of docs/operation.md, the three trackers of one site in turn:
#   bash scripts/shifts20.sh default   (and: bash scripts/shifts20.sh quarry)
# Each writes runs/shift20_<site>_<tracker>/ and its log; about 11-27 min per shift here.
# The table was measured at the limits, before the speed margin (MARGIN=0.2 for operate's default).
set -e
site=$1
case "$site" in
  default) region="-1.5 1.5 16.5 19.5" ;;
  quarry) region="13.6 16.6 -14.5 -11.5" ;;
  *) echo "usage: bash scripts/shifts20.sh default|quarry" >&2; exit 2 ;;
esac
mkdir -p runs
for c in lpv nl lti; do
  html=""
  [ "$c" = lpv ] && html="--html runs/shift20_${site}_$c.html"
  { time wl-drake operate --cycles 20 --scenario "$site" --plant highfidelity --controller "$c" \
      --truck-region $region --truck-yaw-range 0.5 --speed-margin "${MARGIN:-0}" --out "runs/shift20_${site}_$c" $html ; } \
      > "runs/shift20_${site}_$c.log" 2>&1
done
