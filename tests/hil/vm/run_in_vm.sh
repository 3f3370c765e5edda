#!/bin/sh
# Runs a shell command inside the HIL VM (qemu, software emulation, the stock Debian kernel with
# vcan) and returns its exit status; its output is printed and left in RESULTS/console.log.
#   run_in_vm.sh RESULTS_DIR 'command' [timeout_s]
# The host's root is shared read-only; RESULTS_DIR is shared writable at /tmp/out inside.
set -eu
results=$(mkdir -p "$1" && cd "$1" && pwd)
command=$2
timeout_s=${3:-600}
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../../.." && pwd)
build=${SCAPE_HIL_VM_BUILD:-$repo/build/hil-vm}
mkdir -p "$build"
if [ ! -f "$build/initramfs.cpio.gz" ] || [ "$here/init.sh" -nt "$build/initramfs.cpio.gz" ] \
   || [ "$here/build_initramfs.sh" -nt "$build/initramfs.cpio.gz" ]; then
  sh "$here/build_initramfs.sh" "$build"
fi
command -v qemu-system-x86_64 >/dev/null || { echo "qemu-system-x86_64 not found: install qemu-system-x86" >&2; exit 3; }
rm -f "$results/rc" "$results/console.log"
cat > "$results/run.sh" <<SCRIPT
cd "$(pwd)"
# MUJOCO_GL=disable: mujoco's __init__ then skips its GL context and renderer imports (the largest
# part of 'import mujoco' in the emulated CPU); the tree is read-only here, .pyc come from the host.
export SCAPE_HIL_IN_VM=1 PYTHONDONTWRITEBYTECODE=1 MUJOCO_GL=disable OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
${PYTHONPATH:+export PYTHONPATH="$PYTHONPATH"}
$command
SCRIPT
# Two vCPUs (the emulator and the deployment run side by side; TCG runs one host thread per vCPU).
cpus=${SCAPE_HIL_VM_CPUS:-2}
memory=${SCAPE_HIL_VM_MEMORY:-4096}
timeout "$timeout_s" qemu-system-x86_64 -accel tcg,thread=multi -cpu max -smp "$cpus" -m "$memory" -nographic \
  -no-reboot -kernel "$build/vmlinuz" -initrd "$build/initramfs.cpio.gz" \
  -append "console=ttyS0 quiet panic=-1 rdinit=/init scape_repo=$repo" \
  -fsdev local,id=r,path=/,security_model=none,readonly=on,multidevs=remap \
  -device virtio-9p-pci,fsdev=r,mount_tag=hostroot \
  -fsdev local,id=o,path="$results",security_model=none \
  -device virtio-9p-pci,fsdev=o,mount_tag=out > "$results/serial.log" 2>&1 || true
[ -f "$results/console.log" ] && cat "$results/console.log"
if [ ! -f "$results/rc" ]; then
  echo "hil-vm: the VM produced no result (timeout ${timeout_s}s or boot failure); serial log:" >&2
  tail -n 30 "$results/serial.log" >&2
  exit 4
fi
exit "$(cat "$results/rc")"
