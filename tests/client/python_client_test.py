#!/usr/bin/python3
"""A Python client (Debian's python3-grpcio + python3-protobuf, stubs generated at build time by
protoc --python_out and grpc_python_plugin) against a real sigparam-server on a loopback port:
upload, submit, watch, read the result. Exit 0 on success, 1 on any failure (a missing module too)."""
import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server-bin", required=True)
    ap.add_argument("--stubs", required=True)
    ap.add_argument("--data", required=True)
    a = ap.parse_args()
    sys.path.insert(0, a.stubs)
    import grpc
    from sigparam.v1 import sigparam_pb2 as pb
    from sigparam.v1 import sigparam_pb2_grpc as pbg

    tmp = tempfile.mkdtemp(prefix="sigparam-py-")
    port_file = os.path.join(tmp, "port")
    log = open(os.path.join(tmp, "server.log"), "w")
    proc = subprocess.Popen([a.server_bin, "--listen", "127.0.0.1:0", "--port-file", port_file,
                             "--data-dir", os.path.join(tmp, "data")], stdout=log, stderr=log)
    try:
        deadline = time.time() + 30
        while not os.path.exists(port_file):
            if time.time() > deadline or proc.poll() is not None:
                print("server did not start")
                return 1
            time.sleep(0.02)
        addr = "127.0.0.1:" + open(port_file).read().strip()
        channel = grpc.insecure_channel(addr)
        stub = pbg.SigparamStub(channel)
        # (The generated grpc/health/v1 module would shadow the grpcio package, so health is checked
        # by the C++ tests and `sigparam health`.)

        def upload(path):
            data = open(path, "rb").read()
            sha = hashlib.sha256(data).hexdigest()

            def msgs():
                yield pb.UploadBlobRequest(header=pb.UploadHeader(size=len(data), sha256=sha, offset=0))
                for i in range(0, len(data), 1 << 20):
                    yield pb.UploadBlobRequest(chunk=data[i:i + (1 << 20)])
            r = stub.UploadBlob(msgs(), timeout=60)
            assert r.blob_id == sha, r
            return sha

        low = upload(os.path.join(a.data, "mushroom-low.glb"))
        high = upload(os.path.join(a.data, "mushroom-high.glb"))
        req = pb.SubmitJobRequest(request_id="py-1", mesh_blob_id=low, mesh_name="mushroom-low.glb",
                                  signal_blob_id=high, signal_name="mushroom-high.glb",
                                  options=pb.BakeOptions(size=64))
        job = stub.SubmitJob(req, timeout=30).job
        print("submitted", job.id)
        final = None
        stages = []
        for m in stub.WatchJob(pb.WatchJobRequest(job_id=job.id), timeout=120):
            if m.job.progress.stage and (not stages or stages[-1] != m.job.progress.stage):
                stages.append(m.job.progress.stage)
            if m.job.state in (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED, pb.JOB_STATE_CANCELLED):
                final = m.job
                break
        print("stages", stages)
        if final is None or final.state != pb.JOB_STATE_SUCCEEDED:
            print("job did not succeed:", final)
            return 1
        glb = b"".join(c.data for c in stub.ReadArtifact(
            pb.ReadArtifactRequest(job_id=job.id, name="result.glb"), timeout=60))
        assert glb[:4] == b"glTF", glb[:16]
        sizes = {x.name: x.size for x in final.artifacts}
        assert len(glb) == sizes["result.glb"], (len(glb), sizes)
        # Resume by offset: the tail equals the tail.
        tail = b"".join(c.data for c in stub.ReadArtifact(
            pb.ReadArtifactRequest(job_id=job.id, name="result.glb", offset=100), timeout=60))
        assert tail == glb[100:]
        try:
            stub.CancelJob(pb.CancelJobRequest(job_id=job.id), timeout=10)
            print("cancel of a finished job did not fail")
            return 1
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.FAILED_PRECONDITION, e
        print("python client: OK, result.glb %d bytes" % len(glb))
        return 0
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
