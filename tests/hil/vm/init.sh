#!/bin/busybox sh
# /init of the HIL VM: modules, vcan0, the host's root (read-only 9p, cached in the guest: it does
# not change during a run) as the new root with a tmpfs
# /tmp and the writable results share at /tmp/out, then /tmp/out/run.sh; power off.
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
for m in can can-raw can-dev vcan virtio_ring virtio virtio_pci_legacy_dev virtio_pci_modern_dev \
         virtio_pci netfs fscache 9pnet 9pnet_virtio 9p; do
  insmod /lib/modules/$m.ko 2>/dev/null || echo "hil-vm: insmod $m failed"
done
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144,cache=loose hostroot /newroot || { echo "hil-vm: no host root"; poweroff -f; }
mount -t proc proc /newroot/proc
mount -t sysfs sys /newroot/sys
mount -o bind /dev /newroot/dev
mkdir -p /hosttmp && mount -o bind /newroot/tmp /hosttmp
mount -t tmpfs -o size=1g tmpfs /newroot/tmp
# The repository (kernel argument scape_repo, passed to /init as a variable) may lie under the host's
# /tmp, which the scratch tmpfs hides: bind it back at the same path.
case "${scape_repo:-}" in
  /tmp/*) mkdir -p "/newroot$scape_repo" && mount -o bind "/hosttmp${scape_repo#/tmp}" "/newroot$scape_repo" \
            || echo "hil-vm: cannot bind the repository $scape_repo" ;;
esac
mkdir -p /newroot/tmp/out
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 out /newroot/tmp/out || echo "hil-vm: no results share"
chroot /newroot /bin/sh -c 'ip link set up lo; for i in vcan0 vcan1; do ip link add dev $i type vcan && ip link set up $i; done' \
  || echo "hil-vm: vcan0/vcan1 could not be created"
chroot /newroot /bin/sh -c 'cd /tmp && HOME=/tmp /bin/sh /tmp/out/run.sh > /tmp/out/console.log 2>&1; echo $? > /tmp/out/rc'
sync
poweroff -f
