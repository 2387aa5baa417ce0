#!/bin/busybox sh
# /init of the test VM: load the CAN modules, create vcan0 (CAN FD MTU), run every test, print the marker.
/bin/busybox --install -s /bin
export PATH=/usr/sbin:/usr/bin:/sbin:/bin  # iproute2 ip (vcan, mtu) before busybox ip
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
mkdir -p /tmp && mount -t tmpfs tmp /tmp
result=PASS
for m in can-dev can can-raw vcan; do
  insmod /lib/modules/$m.ko || { echo "insmod $m failed"; result=FAIL; }
done
ip link set lo up
ip link add dev vcan0 type vcan && ip link set vcan0 mtu 72 && ip link set vcan0 up || { echo "vcan0 setup failed"; result=FAIL; }
ip -details link show vcan0
cd /tmp
if [ "$result" = PASS ]; then
  for t in /tests/*; do
    [ -x "$t" ] || continue
    filter='*'
    [ -f "$t.filter" ] && filter=$(cat "$t.filter")
    echo "=== RUN $t ($filter)"
    "$t" --gtest_color=no "--gtest_filter=$filter" || { echo "=== FAILED $t"; result=FAIL; }
  done
fi
echo "RETRO_VM_RESULT: $result"
sync
poweroff -f
