"""Archives and the cache: bombs, links and escapes refused with nothing cached; the cache bounded, least
recently used first; interrupted unpacking cleaned; rebuilds byte-identical."""

from __future__ import annotations

import hashlib
import os
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from orchestrator import cache
from orchestrator.archives import ArchiveLimits, check_archive, safe_extract, write_reproducible_zip
from orchestrator.errors import ScenarioError
from orchestrator.ssp import SSD_NAME

COSIM = [sys.executable, "-m", "balloon_app"]


@pytest.fixture
def cache_dir(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("COSIM_CACHE_DIR", str(folder))
    return folder


def cached_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()] if folder.exists() else []


def bomb(path: Path, size: int) -> Path:
    """An .ssp whose one big entry of zeros compresses ~1000:1."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(SSD_NAME, "<ssd:SystemStructureDescription/>")
        with archive.open("resources/zeros.bin", "w", force_zip64=True) as entry:
            block = bytes(1 << 20)
            for _ in range(size >> 20):
                entry.write(block)
    return path


def test_a_zip_bomb_is_refused_in_one_line_and_nothing_is_cached(tmp_path, cache_dir, monkeypatch):
    archive = bomb(tmp_path / "bomb.ssp", 64 << 20)
    assert archive.stat().st_size < 1 << 20
    monkeypatch.setenv("COSIM_ARCHIVE_MAX_BYTES", str(16 << 20))
    done = subprocess.run([*COSIM, "run", str(archive), "--out", str(tmp_path / "out"), "--quiet"],
                          capture_output=True, text=True, env=os.environ)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "zip bomb" in lines[0] and "COSIM_ARCHIVE_MAX_BYTES" in lines[0], done.stderr
    assert cached_files(cache_dir) == []
    assert not any(p.name.startswith(cache.SCRATCH_PREFIX) for p in cache_dir.rglob("*"))


def test_a_header_that_understates_its_size_is_refused_and_nothing_is_cached(tmp_path, cache_dir):
    archive = tmp_path / "liar.fmu"
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zipped:
        zipped.writestr("modelDescription.xml", bytes(8 << 20))
    data = bytearray(archive.read_bytes())
    record = data.rfind(b"PK\x01\x02")  # the central directory's record of the entry
    assert int.from_bytes(data[record + 24:record + 28], "little") == 8 << 20
    data[record + 24:record + 28] = (1024).to_bytes(4, "little")  # declares 1 kB
    archive.write_bytes(bytes(data))
    with pytest.raises(ScenarioError, match="liar.fmu"):
        cache.extracted(archive, "fmu")
    assert cached_files(cache_dir) == []


def test_entry_count_limit(tmp_path):
    path = tmp_path / "many.zip"
    write_reproducible_zip(path, {f"f{i}.txt": b"x" for i in range(50)})
    with zipfile.ZipFile(path) as archive:
        check_archive(archive, "many.zip", ArchiveLimits(max_entries=50))
        with pytest.raises(ScenarioError, match="51|50 entries, more than the 49 allowed"):
            check_archive(archive, "many.zip", ArchiveLimits(max_entries=49))


@pytest.mark.parametrize("kind, expected", [
    (stat.S_IFLNK, "symbolic link"), (stat.S_IFCHR, "device or special file"), (stat.S_IFIFO, "device or special file")])
def test_links_and_devices_are_refused(tmp_path, kind, expected):
    path = tmp_path / "special.zip"
    with zipfile.ZipFile(path, "w") as archive:
        info = zipfile.ZipInfo("resources/evil")
        info.create_system = 3
        info.external_attr = (kind | 0o777) << 16
        archive.writestr(info, "/etc/passwd")
    with pytest.raises(ScenarioError, match=expected):
        safe_extract(path, tmp_path / "out", "special.zip")
    assert not (tmp_path / "out" / "resources" / "evil").exists()


@pytest.mark.parametrize("name", ["../escape.txt", "/etc/escape.txt", "resources/../../escape.txt"])
def test_names_outside_the_archive_are_refused(tmp_path, name):
    path = tmp_path / "escape.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(name, "x")
    with pytest.raises(ScenarioError, match="points outside the archive"):
        safe_extract(path, tmp_path / "out", "escape.zip")
    assert not (tmp_path / "escape.txt").exists()


def random_archive(path: Path, size: int) -> Path:
    return write_reproducible_zip(path, {"blob.bin": os.urandom(size)})


def test_the_cache_is_pruned_least_recently_used_first_to_its_bound(tmp_path, cache_dir, monkeypatch):
    archives = [random_archive(tmp_path / f"a{i}.zip", 1 << 20) for i in range(4)]
    folders = [cache.extracted(a, "fmu") for a in archives]
    now = time.time()
    for age, folder in zip((4000, 3000, 2000, 1000), folders):  # a0 least recently used
        os.utime(folder, (now - age, now - age))
    cache.extracted(archives[1], "fmu")  # used again: now the most recent
    removed = cache.prune(int(2.5 * (1 << 20)))
    assert sorted(e.path.name for e in removed) == sorted(f.name for f in (folders[0], folders[2]))
    assert [f.is_dir() for f in folders] == [False, True, False, True]
    total = sum(e.size for e in cache.entries())
    assert total <= 2.5 * (1 << 20)


def test_entries_in_use_are_spared_even_over_the_bound(tmp_path, cache_dir):
    folders = [cache.extracted(random_archive(tmp_path / f"b{i}.zip", 1 << 19), "ssp") for i in range(3)]
    assert cache.prune(0) == []  # all used within IN_USE_S
    assert all(f.is_dir() for f in folders)
    assert len(cache.prune(0, now=time.time() + cache.IN_USE_S + 1)) == 3


def test_interrupted_unpacking_is_cleaned_and_a_live_ones_kept(tmp_path, cache_dir):
    shelf = cache_dir / "fmu"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = shelf / f"{cache.SCRATCH_PREFIX}{dead.pid}-abc"
    live = shelf / f"{cache.SCRATCH_PREFIX}{os.getpid()}-def"
    for folder in (stale, live):
        folder.mkdir(parents=True)
        (folder / "half.bin").write_bytes(b"x" * 100)
    cache.extracted(random_archive(tmp_path / "c.zip", 1000), "fmu")  # adding an entry prunes
    assert not stale.exists() and live.exists()


def test_cosim_cache_lists_sizes_and_cleans(tmp_path, cache_dir):
    cache.extracted(random_archive(tmp_path / "d.zip", 3 << 20), "fmu")
    env = {**os.environ, "COSIM_CACHE_MAX_BYTES": str(5 << 20)}
    listed = subprocess.run([*COSIM, "cache"], capture_output=True, text=True, env=env)
    assert listed.returncode == 0, listed.stderr
    assert "1 entries, 3.1 MB of 5 MB" in listed.stdout and " 3.1 MB  last used " in listed.stdout, listed.stdout
    cleaned = subprocess.run([*COSIM, "cache", "--clean"], capture_output=True, text=True, env=env)
    assert "removed 1 entries (3.1 MB)" in cleaned.stdout and "0 entries, 0.0 MB" in cleaned.stdout, cleaned.stdout
    assert cached_files(cache_dir) == []
    bad = subprocess.run([*COSIM, "cache"], capture_output=True, text=True,
                         env={**os.environ, "COSIM_CACHE_MAX_BYTES": "lots"})
    assert bad.returncode == 2 and "COSIM_CACHE_MAX_BYTES='lots'" in bad.stderr and "Traceback" not in bad.stderr


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_rebuilds_from_the_same_sources_are_byte_identical_and_add_nothing_to_the_cache(tmp_path, cache_dir):
    """Every FMU and a packed scenario, built twice into different folders."""
    from balloon_app.build import pack_source
    from balloon_app.library import SCENARIO_SOURCES

    built = []
    for attempt in ("one", "two"):
        out = tmp_path / attempt / "fmus"
        done = subprocess.run([sys.executable, "-m", "fmus.build", "--out", str(out)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        pack_source(SCENARIO_SOURCES / "paper_closed_loop.toml", out, tmp_path / attempt / "paper.ssp")
        built.append({**digests(out), "paper.ssp": hashlib.sha256((tmp_path / attempt / "paper.ssp").read_bytes()).hexdigest()})
    assert len(built[0]) == 7 and built[0] == built[1]
    for attempt in ("one", "two"):
        cache.extracted(tmp_path / attempt / "paper.ssp", "ssp")
    assert len(cache.entries()) == 1
    with zipfile.ZipFile(tmp_path / "one" / "fmus" / "Ugv.fmu") as archive:
        binary = archive.read("binaries/linux64/Ugv.so")
    assert str(tmp_path).encode() not in binary and b"/tmp/" not in binary


def test_a_scenario_unpacked_ahead_leaves_its_first_run_nothing_to_unpack(tmp_path, cache_dir, built_fmus):
    """orchestrator.run.unpack_ahead (what `cosim build` does for every scenario it packs): the .ssp and each FMU
    in it are in the cache, and the first run then adds no entry and touches no file of it."""
    from balloon_app.build import pack_source
    from balloon_app.library import SCENARIO_SOURCES
    from orchestrator.run import RunOptions, run, unpack_ahead

    archive = pack_source(SCENARIO_SOURCES / "robots_at_rest.toml", built_fmus["Ugv"].parent, tmp_path / "rest.ssp")
    unpack_ahead(archive)
    kinds = sorted(entry.kind for entry in cache.entries())
    assert kinds == ["fmu", "fmu", "ssp"]  # BalloonPlant and Ugv (once for the three robots), the scenario
    before = {p: p.stat().st_mtime_ns for p in cached_files(cache_dir)}
    assert run(archive, RunOptions(out=tmp_path / "run", stop_time=0.1)).status == "completed"
    assert {p: p.stat().st_mtime_ns for p in cached_files(cache_dir)} == before
