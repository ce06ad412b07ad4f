#!/bin/sh
# Unwritable outputs of `vilrt run --dump-outputs` and `vilrt segment -o`: a clear error naming the
# directory or file, rc 2, and no partial set of files left behind.
# Usage: output_faults.sh VILRT PLAN KITTI_OBJECT_DIR SCRATCH
set -u
VILRT=$1 PLAN=$2 KO=$3 T=$4
rm -rf "$T"; mkdir -p "$T"
fails=0
check() {  # check NAME RC WANT_RC OUTPUT REGEX
  if [ "$2" -ne "$3" ] || ! printf '%s' "$4" | grep -Eq -- "$5"; then
    echo "FAIL $1: rc $2 (want $3), output:"; printf '%s\n' "$4"; fails=$((fails + 1))
  else echo "ok   $1"; fi
}
FRAME="--rgb $KO/image_2/000000.png --lidar $KO/velodyne/000000.bin --calib $KO/calib/000000.txt"
echo x > "$T/file"

# 1. output directory below a regular file (cannot be created, even by root)
out=$("$VILRT" run "$PLAN" --dump-outputs "$T/file/out" 2>&1); rc=$?
check run_uncreatable_dir $rc 2 "$out" "--dump-outputs '$T/file/out': cannot create the directory"
out=$("$VILRT" segment --plan "$PLAN" $FRAME --threads 2 -o "$T/file/seg" 2>&1); rc=$?
check segment_uncreatable_dir $rc 2 "$out" "output directory '$T/file/seg': cannot create"

# 1b. an existing directory that cannot be written: refused before the inference runs (no timing
# line). As root, permission bits do not stop writes, so /proc (no files can be created) stands in.
if [ "$(id -u)" -eq 0 ]; then RO=/proc; else RO="$T/readonly"; mkdir -p "$RO"; chmod 0555 "$RO"; fi
out=$("$VILRT" run "$PLAN" --dump-outputs "$RO" 2>&1); rc=$?
check run_unwritable_dir $rc 2 "$out" "--dump-outputs '$RO': the directory is not writable"
if printf '%s' "$out" | grep -Eq "executor: [0-9.]+ ms"; then
  echo "FAIL run_unwritable_dir_before_inference: the inference ran first"; fails=$((fails + 1))
else echo "ok   run_unwritable_dir_before_inference"; fi

# 2. one file of the set cannot be written (a directory in its place): the others are removed
mkdir -p "$T/seg/prob.png"
out=$("$VILRT" segment --plan "$PLAN" $FRAME --threads 2 -o "$T/seg" 2>&1); rc=$?
check segment_partial $rc 2 "$out" "prob.png"
left=$(ls "$T/seg" | grep -v '^prob.png$' || true)
if [ -n "$left" ]; then echo "FAIL segment_partial: files left behind: $left"; fails=$((fails + 1)); else echo "ok   segment_partial_cleanup"; fi
mkdir -p "$T/run/logits.f32"
out=$("$VILRT" run "$PLAN" --dump-outputs "$T/run" 2>&1); rc=$?
check run_partial $rc 2 "$out" "logits.f32.*cannot open for writing"
left=$(ls "$T/run" | grep -v '^logits.f32$' || true)
if [ -n "$left" ]; then echo "FAIL run_partial: files left behind: $left"; fails=$((fails + 1)); else echo "ok   run_partial_cleanup"; fi

# 3. a full disk (/dev/full as the file): the write error is reported, rc 2
if [ -w /dev/full ]; then
  mkdir -p "$T/full"; ln -sf /dev/full "$T/full/logits.f32"
  out=$("$VILRT" run "$PLAN" --dump-outputs "$T/full" 2>&1); rc=$?
  check run_disk_full $rc 2 "$out" "logits.f32.*write failed"
fi
[ $fails -eq 0 ] && echo "output faults: all passed"
exit $fails
