#!/usr/bin/env bash
# Writes what the program prints for a fixed set of inputs and option sets into
# OUT_DIR, so that a refactoring can be checked to change no output:
#   scripts/snapshot.sh build/bin/magcal /tmp/before
#   ... change the code, rebuild ...
#   scripts/snapshot.sh build/bin/magcal /tmp/after && diff -r /tmp/before /tmp/after
# Inputs: the example recording, the fuzz corpus (tests/fuzz_corpus) and the
# real recordings in tests/data. For each: the text view, the JSON and the exit
# status under several option sets (default; --method all; --robust huber with
# the analytic correction; --model diagonal without fallback; --gauge
# symmetric with a field; --keep-outliers), the firmware exports of the
# example, and the report folders of seven kinds of recording. Timings are
# not printed, so the files are deterministic.
set -uo pipefail
cd "$(dirname "$0")/.."
magcal="${1:?usage: scripts/snapshot.sh MAGCAL OUT_DIR}"
out="${2:?usage: scripts/snapshot.sh MAGCAL OUT_DIR}"
mkdir -p "$out"

option_sets=(
  "default|"
  "all|--method all"
  "huber|--robust huber --bias-correction analytic"
  "diagonal|--model diagonal --no-fallback"
  "symmetric|--gauge symmetric --field 50"
  "keep|--keep-outliers"
)

run() {  # name, then the program's arguments
  local name="$1"
  shift
  "$magcal" "$@" >"$out/$name.out" 2>"$out/$name.err"
  echo "$?" >"$out/$name.rc"
}

inputs=(examples/data/hmc2003_turntable.csv)
for f in tests/fuzz_corpus/*; do
  [ "$(basename "$f")" = README.md ] || inputs+=("$f")
done
declare -A columns=(
  [tests/data/accmag-ck-explorer/acc_mag_log.csv]="--columns mx,my,mz"
  [tests/data/fusion-xio/sensor_data.csv]="--columns 'Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)'"
  [tests/data/qmc5883l-tomisuarez2/filtered_raw_data.csv]="--columns mx,my,mz --skip-lines 2"
  [tests/data/qmc5883l-tomisuarez2/noisy_raw_data.csv]="--columns mx,my,mz --skip-lines 2"
  [tests/data/px4-mag-data1/px4_mag_data1.csv]="--columns x_gauss,y_gauss,z_gauss"
  [tests/data/px4-ulog-pyulog/sample.ulg]=""
  [tests/data/px4-ulog-pyulog/sample_log_small.ulg]=""
  [tests/data/px4-ulog-pyulog/sample_appended_multiple.ulg]=""
)
for f in "${!columns[@]}"; do inputs+=("$f"); done

for f in "${inputs[@]}"; do
  base="$(echo "$f" | tr '/' '_')"
  extra="${columns[$f]:-}"
  for set in "${option_sets[@]}"; do
    label="${set%%|*}"
    opts="${set#*|}"
    eval "run \"\$base.\$label\" calibrate \"\$f\" --json - $extra $opts"
  done
done

example=examples/data/hmc2003_turntable.csv
"$magcal" calibrate "$example" --units uT --json "$out/example.json" -q >/dev/null 2>&1
for format in px4 ardupilot matlab c json; do
  run "export.$format" export "$out/example.json" --format "$format"
done
# The paths the program prints name the output folder: write them relative.
sed -i "s#$out/##g" "$out"/*.out "$out"/*.err

# The reports: every file of each folder (HTML, gnuplot scripts, data, figures).
report() {  # name, then the program's arguments after `report`
  local name="$1"
  shift
  "$magcal" report "$@" -o "$out/report.$name" >"$out/report.$name.log" 2>&1
  echo "$?" >"$out/report.$name.rc"
}
report turntable "$example"
report turntable_static "$example" --method all --rate 50 \
  --static tests/data/px4-mag-data1/px4_mag_data1.csv --static-columns x_gauss,y_gauss,z_gauss
report free tests/data/px4-mag-data1/px4_mag_data1.csv --columns x_gauss,y_gauss,z_gauss
report hand tests/data/qmc5883l-tomisuarez2/filtered_raw_data.csv --columns mx,my,mz --skip-lines 2
report ulog tests/data/px4-ulog-pyulog/sample_log_small.ulg
report partial tests/fuzz_corpus/turntable_noisy_partial.csv
report static_detect tests/data/fusion-xio/sensor_data.csv --static-detect \
  --columns 'Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)'
sed -i "s#$out/##g" "$out"/report.*.log
echo "snapshot: $(find "$out" -type f | wc -l) files in $out"
