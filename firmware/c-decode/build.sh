#!/usr/bin/env bash
# Builds the C example: gcz-core's C ABI as a static library for
# thumbv7em-none-eabihf (firmware/gcz-core-capi), then main.c and startup.c
# with arm-none-eabi-gcc against it and include/gcz_core.h. Prints the ELF's
# path.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
fw="$here/.."
(cd "$fw" && cargo build --release --quiet -p gcz-core-capi) >&2
lib="$fw/target/thumbv7em-none-eabihf/release/libgcz_core_capi.a"
out="$fw/target/c-decode.elf"
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 \
  -O2 -g -std=c11 -Wall -Wextra -Werror -ffunction-sections -fdata-sections \
  -I "$fw/gcz-core-capi/include" -nostdlib -T "$here/link.ld" \
  -Wl,--gc-sections -Wl,--no-warn-rwx-segments \
  "$here/startup.c" "$here/main.c" "$lib" -lgcc -o "$out" 2> >(grep -v 'GNU-stack\|will be removed' >&2)
echo "$out"
