#!/usr/bin/env bash
# Runs a libFuzzer campaign on the fuzz targets of fuzz/ (fuzz/README.md), one target at a time, and prints one
# summary line per target: executions, seconds, coverage (cov: edges, ft: features) and findings.
# Usage: scripts/fuzz.sh [--minutes N] [--runs N] [--keep-corpus] [TARGET...]
#   --minutes N     time per target (default 1; fractions allowed)
#   --runs N        also stop a target after N executions
#   --keep-corpus   merge the new inputs into fuzz/corpus/TARGET (default: the campaign works on a scratch copy)
#   TARGET...       names of fuzz/targets/*.cpp (default: all)
# Configures and builds the `fuzz` preset (clang-14) when needed. Exits 1 when a target has a finding (crash-*,
# leak-*, timeout-*, oom-* files, listed with the log): see fuzz/README.md for turning one into a regression input.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
minutes=1
runs=0
keep=0
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --keep-corpus) keep=1; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1'" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ ${#targets[@]} -eq 0 ]; then
  for source in "$here"/fuzz/targets/*.cpp; do targets+=("$(basename "$source" .cpp)"); done
fi
for target in "${targets[@]}"; do
  [ -f "$here/fuzz/targets/$target.cpp" ] || { echo "fuzz.sh: no fuzz target '$target' (fuzz/targets/)" >&2; exit 2; }
done
seconds="$(awk -v m="$minutes" 'BEGIN { s = int(m * 60); print (s < 1 ? 1 : s) }')"

cd "$here"
[ -f build/fuzz/build.ninja ] || cmake --preset fuzz > /dev/null
nice -n 10 cmake --build --preset fuzz > /dev/null

# Known third-party leaks (fuzz/lsan.supp says which and why).
export LSAN_OPTIONS="suppressions=$here/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
# Logs and findings stay in this scratch folder after the run (its path is printed) for reproducing a finding.
scratch="$(mktemp -d "${TMPDIR:-/tmp}/eti-fuzz.XXXXXX")"
echo "fuzz.sh: ${#targets[@]} target(s), ${seconds} s each; logs and findings in $scratch"
printf '%-20s %12s %8s %8s %8s %8s  %s\n' target executions seconds cov ft corpus findings
failed=0
for target in "${targets[@]}"; do
  work="$scratch/$target"
  mkdir -p "$work/corpus" "$work/findings"
  # Seeds: the committed corpus and the regression inputs; the campaign adds to the scratch copy only.
  find "fuzz/corpus/$target" "fuzz/regressions/$target" -maxdepth 1 -type f ! -name '.*' \
    -exec cp {} "$work/corpus/" \; 2> /dev/null || true
  options=(-max_total_time="$seconds" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048
           -artifact_prefix="$work/findings/")
  [ "$runs" != 0 ] && options+=(-runs="$runs")
  [ -f "fuzz/dict/$target.dict" ] && options+=(-dict="fuzz/dict/$target.dict")
  start=$(date +%s)
  nice -n 10 "build/fuzz/fuzz/fuzz_$target" "${options[@]}" "$work/corpus" > "$work/log" 2>&1 || true
  elapsed=$(( $(date +%s) - start ))
  executions="$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log" | tail -1)"
  coverage="$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$work/log" | tail -1 || true)"
  cov="$(echo "$coverage" | awk '{print $2}')"
  ft="$(echo "$coverage" | awk '{print $4}')"
  mapfile -t findings < <(find "$work/findings" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
                                -o -name 'oom-*' \) | sort)
  printf '%-20s %12s %8s %8s %8s %8s  %s\n' "$target" "${executions:-?}" "$elapsed" "${cov:-?}" "${ft:-?}" \
    "$(find "$work/corpus" -type f | wc -l)" "${#findings[@]}"
  if [ ${#findings[@]} -gt 0 ]; then
    failed=1
    printf '  finding: %s\n' "${findings[@]}"
    echo "  log: $work/log"
  fi
  if [ "$keep" = 1 ]; then
    nice -n 10 "build/fuzz/fuzz/fuzz_$target" -merge=1 "fuzz/corpus/$target" "$work/corpus" > "$work/merge.log" 2>&1
  fi
done
exit $failed
