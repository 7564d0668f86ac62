#!/usr/bin/env bash
# Every VirtualPrinter fault mode of tests/octoprint/run.sh, one line in
# flight and pipelined (--pipeline --rx-buffer 64: VirtualPrinter's receive
# buffer is 64 bytes), each run bounded by RUN_TIMEOUT. Fails if any run
# fails. Used by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build -q --bin gcz
export GCZ="${CARGO_TARGET_DIR:-target}/debug/gcz"
failed=()
start=$(date +%s)
for mode in resend missing_lineno checksum_mismatch resend_ratio sendBusy okBeforeCommandOutput forceChecksum defaults; do
  for flow in "" "--pipeline --rx-buffer 64"; do
    # shellcheck disable=SC2086
    if ! tests/octoprint/run.sh "$mode" $flow; then
      failed+=("$mode${flow:+ $flow}")
    fi
  done
done
echo "VirtualPrinter runs took $(( $(date +%s) - start )) s"
if [ ${#failed[@]} -gt 0 ]; then
  printf 'failed: %s\n' "${failed[@]}" >&2
  exit 1
fi
