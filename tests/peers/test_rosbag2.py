"""Bags as `ros2 bag record` writes them, made by an independent writer (rosbags): rosbag2
directories in mcap and in sqlite3 storage, a split one (two storage files listed in order), and a
bare `.db3` replay with the same plans as the shipped bare `.mcap`; a rosbag2 directory written by
`preshape replay --out DIR` opens in rosbags with the counts and REP 2011 type hashes its
metadata.yaml states."""
import json
import shutil
import subprocess
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from ruamel.yaml import YAML

ROOT = Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
WORK = ROOT / "target" / "peer-rosbag2"
SOURCES = ["prism", "camera_clutter"]


def messages(bag):
    """(topic, type, definition, hash, log time, raw bytes) of every message, in order."""
    out = []
    with AnyReader([bag]) as r:
        for conn, stamp, raw in r.messages():
            digest = r.typestore.hash_rihs01(conn.msgtype)
            out.append((conn.topic, conn.msgtype, conn.msgdef.data, digest, stamp, raw))
    return out


def write(path, msgs, storage):
    """A rosbag2 directory of `msgs` by rosbags' writer."""
    with Writer(path, version=9, storage_plugin=storage) as w:
        conns = {}
        for topic, ty, msgdef, digest, stamp, raw in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, ty, msgdef=msgdef, rihs01=digest)
            w.write(conns[topic], stamp, raw)


def split(path, msgs, storage):
    """A split bag: the first half and the rest in two storage files, one metadata.yaml listing
    both in order (rosbag2's layout after `--max-bag-size`), merged from two rosbags bags."""
    half = len(msgs) // 2
    parts = [WORK / f"{path.name}-part{i}" for i in (0, 1)]
    for p, chunk in zip(parts, [msgs[:half], msgs[half:]]):
        shutil.rmtree(p, ignore_errors=True)
        write(p, chunk, storage)
    path.mkdir()
    yaml = YAML(typ="safe")
    metas = [yaml.load((p / "metadata.yaml").read_text())["rosbag2_bagfile_information"] for p in parts]
    merged = dict(metas[0])
    merged["relative_file_paths"], merged["files"] = [], []
    for i, (p, m) in enumerate(zip(parts, metas)):
        (src,) = m["relative_file_paths"]
        name = f"{path.name}_{i}{Path(src).suffix}"
        shutil.copy(p / src, path / name)
        merged["relative_file_paths"].append(name)
        merged["files"].append({**m["files"][0], "path": name})
    merged["message_count"] = sum(m["message_count"] for m in metas)
    counts = {}
    for m in metas:
        for t in m["topics_with_message_count"]:
            counts.setdefault(t["topic_metadata"]["name"], [t, 0])[1] += t["message_count"]
    merged["topics_with_message_count"] = [{**t, "message_count": n} for t, n in counts.values()]
    with (path / "metadata.yaml").open("w") as f:
        yaml.dump({"rosbag2_bagfile_information": merged}, f)
    return parts


def replay(bag, name):
    summary = WORK / f"{name}.json"
    r = subprocess.run([str(BIN), "replay", str(bag), "--summary", str(summary)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(summary.read_text())


@pytest.fixture(scope="module", autouse=True)
def work():
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: build with cargo build --release first")
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    yield
    shutil.rmtree(WORK, ignore_errors=True)


@pytest.mark.parametrize("source", SOURCES)
def test_rosbag2_directories_and_db3_files_replay_as_the_mcap_does(source):
    bare = ROOT / "bags" / f"{source}.mcap"
    want = replay(bare, f"{source}-bare")
    assert want and any(p["grasps"] for p in want), "the shipped bag plans grasps"
    msgs = messages(bare)
    made = {
        "mcap": WORK / f"{source}-mcap",
        "sqlite3": WORK / f"{source}-sqlite3",
        "split-mcap": WORK / f"{source}-split-mcap",
        "split-sqlite3": WORK / f"{source}-split-sqlite3",
    }
    write(made["mcap"], msgs, StoragePlugin.MCAP)
    write(made["sqlite3"], msgs, StoragePlugin.SQLITE3)
    split(made["split-mcap"], msgs, StoragePlugin.MCAP)
    split(made["split-sqlite3"], msgs, StoragePlugin.SQLITE3)
    # The split bags are whole bags to rosbags too.
    for kind in ("split-mcap", "split-sqlite3"):
        assert [m[5] for m in messages(made[kind])] == [m[5] for m in msgs]
    for kind, path in made.items():
        assert replay(path, f"{source}-{kind}") == want, kind
    (db3,) = (made["sqlite3"]).glob("*.db3")
    assert replay(db3, f"{source}-db3") == want


def test_a_written_rosbag2_directory_opens_in_rosbags_with_its_stated_counts():
    out = WORK / "replayed"
    r = subprocess.run([str(BIN), "replay", str(ROOT / "bags" / "prism.mcap"), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (out / "metadata.yaml").exists() and (out / "replayed_0.mcap").exists()
    with Reader(out) as reader:
        stated = {c.topic: c.msgcount for c in reader.connections}
        assert reader.message_count == sum(stated.values())
        counted = {}
        stamps = []
        for conn, stamp, _ in reader.messages():
            counted[conn.topic] = counted.get(conn.topic, 0) + 1
            stamps.append(stamp)
        assert counted == stated
        assert reader.start_time == min(stamps) and reader.end_time == max(stamps) + 1
    # Each topic's type_description_hash is REP 2011's hash of its type, as rosbags computes it
    # from the recorded definitions (AnyReader also refuses a bag whose hashes disagree).
    with AnyReader([out]) as r:
        assert len(r.connections) >= 6
        for c in r.connections:
            assert c.digest.startswith("RIHS01_") and c.digest == r.typestore.hash_rihs01(c.msgtype), c
    # Every message decodes by its recorded definition, as the bare file's do.
    with AnyReader([out]) as r:
        plans = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages() if c.topic == "/preshape/grasp_plan"]
    assert len(plans) == 3 and all(p.grasps for p in plans)
    # A directory that exists is not written over, as ros2 bag record refuses it.
    r = subprocess.run([str(BIN), "replay", str(ROOT / "bags" / "prism.mcap"), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "exists" in r.stderr, r.stderr
