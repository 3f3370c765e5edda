#!/bin/sh
# Builds the HIL VM's initramfs from the installed Debian packages (busybox-static, linux-image-amd64):
# busybox as the userland, the CAN, virtio and 9p modules of the stock kernel, and init.sh as /init.
#   build_initramfs.sh OUT_DIR   -> OUT_DIR/initramfs.cpio.gz, OUT_DIR/vmlinuz
set -eu
out=$1
here=$(cd "$(dirname "$0")" && pwd)
kernel=$(ls /boot/vmlinuz-* 2>/dev/null | sort -V | tail -n 1)
[ -n "$kernel" ] || { echo "no kernel in /boot: install linux-image-amd64" >&2; exit 3; }
version=${kernel#/boot/vmlinuz-}
modules=/lib/modules/$version/kernel
busybox=$(command -v busybox || true)
[ -n "$busybox" ] || { echo "busybox not found: install busybox-static" >&2; exit 3; }
if ! file -L "$busybox" 2>/dev/null | grep -q "statically linked" && [ -x /bin/busybox ]; then busybox=/bin/busybox; fi
root=$out/initramfs
rm -rf "$root"
mkdir -p "$root/bin" "$root/lib/modules" "$root/proc" "$root/sys" "$root/dev" "$root/newroot"
cp "$busybox" "$root/bin/busybox"
for m in net/can/can net/can/can-raw drivers/net/can/dev/can-dev drivers/net/can/vcan \
         drivers/virtio/virtio_ring drivers/virtio/virtio drivers/virtio/virtio_pci_legacy_dev \
         drivers/virtio/virtio_pci_modern_dev drivers/virtio/virtio_pci fs/netfs/netfs fs/fscache/fscache \
         net/9p/9pnet net/9p/9pnet_virtio fs/9p/9p; do
  src=$modules/$m.ko
  [ -f "$src" ] || { echo "kernel module missing: $src" >&2; exit 3; }
  cp "$src" "$root/lib/modules/"
done
cp "$here/init.sh" "$root/init"
chmod +x "$root/init"
(cd "$root" && find . | cpio -o -H newc --quiet | gzip -1) > "$out/initramfs.cpio.gz"
cp "$kernel" "$out/vmlinuz"
echo "$version" > "$out/kernel-version"
