#!/usr/bin/env python3
"""ctest: the Python example client against real sai-rt + sai-host (ipc:// in a temp dir)."""
import argparse
import shutil
import subprocess
import sys
import tempfile
import time

from sai.v1 import sai_pb2 as pb
from sai_client import SaiClient


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--robot", required=True)
    a = ap.parse_args()
    d = tempfile.mkdtemp(prefix="sai_py_")
    rt_ep, op_ep = "ipc://%s/rt" % d, "ipc://%s/op" % d
    rt = subprocess.Popen([a.bin + "/rt/sai-rt", "--robot", a.robot, "--hal", "sim", "--duration", "60",
                           "--host-endpoint", rt_ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    host = subprocess.Popen([a.bin + "/host/sai-host", "--robot", a.robot, "--insecure", "--listen", op_ep,
                             "--rt", rt_ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ok = False
    try:
        c = SaiClient(op_ep, name="py-test")
        assert c.welcome.robot == "jaco2", c.welcome
        st = c.robot_state(5000)
        assert st is not None and len(st.arms) == 1, "no telemetry"
        arm = st.arms[0]
        p, q = arm.ee_pose.position, arm.ee_pose.orientation
        r = c.teleop(arm.arm, (p.x, p.y, p.z), (q.w, q.x, q.y, q.z), 1)
        assert r.error.code == pb.Error.NO_LEASE, r
        assert c.lease().lease_reply.held
        for i in range(100):
            r = c.teleop(arm.arm, (p.x, p.y, p.z + 0.0002 * i), (q.w, q.x, q.y, q.z), i + 2)
            assert r.WhichOneof("body") == "ok", r
            time.sleep(0.01)
        r = c.teleop("nope", (p.x, p.y, p.z), (q.w, q.x, q.y, q.z), 200)
        assert r.error.code == pb.Error.UNKNOWN_ARM, r
        end = time.monotonic() + 5
        moved = False
        while time.monotonic() < end and not moved:
            s = c.robot_state()
            moved = s is not None and s.arms[0].ee_pose.position.z > p.z + 0.005
        assert moved, "the end effector did not follow"
        status = c.status().status
        assert status.lease_holder == "py-test", status
        c.lease(pb.LeaseRequest.RELEASE)
        c.close()
        ok = True
        print("python client: OK")
    finally:
        for p_ in (host, rt):
            p_.terminate()
            try:
                p_.wait(10)
            except subprocess.TimeoutExpired:
                p_.kill()
        shutil.rmtree(d, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
