"""`gesture-hri data fetch` against a local http.server on 127.0.0.1 (no internet)."""
import functools
import http.server
import shutil
import socket
import threading

import h5py
import numpy as np
import pytest

from gesture_hri.cli.main import main as cli_main
from gesture_hri.data import fetch as fetch_mod
from gesture_hri.data.fetch import FetchError, ManifestEntry, fetch, fetch_file, sha256_of

EULER = "SG24_dataset_euler.h5"


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture
def server(tmp_path):
    """Serve tmp_path/srv at http://127.0.0.1:<port>; yields (root dir, base url, request log)."""
    root = tmp_path / "srv"
    (root / "dataset").mkdir(parents=True)
    requests = []

    class Handler(_QuietHandler):
        def do_GET(self):
            requests.append(self.path)
            super().do_GET()

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(root)))
    thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    yield root, f"http://127.0.0.1:{httpd.server_address[1]}", requests
    httpd.shutdown()
    httpd.server_close()
    thread.join(timeout=5)


@pytest.fixture
def shared_euler(uc2017_dir):
    return uc2017_dir / EULER


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _static_file(path, n=24):
    with h5py.File(path, "w") as f:
        f["Predictors"] = np.random.default_rng(0).uniform(0, 100, (28, n))
        f["Target"] = (np.arange(n) % 24 + 1).reshape(1, n).astype(np.int8)
        f["User"] = np.full((1, n), 8, dtype=np.int8)
    return path


def test_manifest_hash_matches_shared_copy(shared_euler):
    assert sha256_of(shared_euler) == fetch_mod.MANIFEST[EULER].sha256
    assert shared_euler.stat().st_size == fetch_mod.MANIFEST[EULER].size


def test_fetch_success_verifies_and_is_atomic(server, shared_euler, tmp_path):
    root, base, requests = server
    shutil.copy(shared_euler, root / "dataset" / EULER)
    dest = tmp_path / "cache"
    dest.mkdir()
    (dest / f"{EULER}.part").write_text("a file of the user's")  # not the download's: left alone
    (dest / f".{EULER}.tmp-999999999-0123abcd").write_text("half")  # a killed download's (no such pid): cleared
    [(path, verified)] = fetch([EULER], dest, base)
    assert verified and path == dest / EULER
    assert sha256_of(path) == fetch_mod.MANIFEST[EULER].sha256
    assert sorted(p.name for p in dest.iterdir()) == [EULER, f"{EULER}.part"]  # no temporary left behind
    assert (dest / f"{EULER}.part").read_text() == "a file of the user's"
    assert requests == [f"/dataset/{EULER}"]
    fetch([EULER], dest, base)  # a verified copy is not downloaded again
    assert len(requests) == 1
    fetch([EULER], dest, base, force=True)
    assert len(requests) == 2


def test_fetch_checksum_mismatch_discards_file(server, tmp_path):
    root, base, _ = server
    _static_file(root / "dataset" / EULER)
    dest = tmp_path / "cache"
    with pytest.raises(FetchError, match="SHA-256 mismatch for SG24_dataset_euler.h5"):
        fetch([EULER], dest, base)
    assert not dest.exists() or not list(dest.iterdir())


def test_allow_unverified_needs_a_valid_file(server, tmp_path):
    root, base, _ = server
    _static_file(root / "dataset" / EULER)
    [(path, verified)] = fetch([EULER], tmp_path / "a", base, allow_unverified=True)
    assert not verified and path.is_file()
    (root / "dataset" / EULER).write_bytes(b"garbage" * 100)
    with pytest.raises(FetchError, match="not a valid UC2017 file"):
        fetch([EULER], tmp_path / "b", base, allow_unverified=True)
    assert not list((tmp_path / "b").iterdir())


def test_file_without_known_hash_is_refused_by_default(server, tmp_path):
    root, base, _ = server
    entry = fetch_mod.MANIFEST["DG10_dataset_euler.h5"]
    assert entry.sha256 is None  # never a made-up hash
    (root / entry.path).write_bytes(b"whatever")
    with pytest.raises(FetchError, match="no known SHA-256"):
        fetch_file(entry, tmp_path / "c", base)


def test_custom_entry_and_http_errors(server, tmp_path):
    root, base, _ = server
    (root / "payload.bin").write_bytes(b"abc")
    good = ManifestEntry("payload.bin", "payload.bin",
                         "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad", 3, "test")
    path, verified = fetch_file(good, tmp_path / "d", base)
    assert verified and path.read_bytes() == b"abc"
    missing = ManifestEntry("absent.bin", "absent.bin", good.sha256, 3, "test")
    with pytest.raises(FetchError, match="HTTP 404"):
        fetch_file(missing, tmp_path / "d", base)
    with pytest.raises(FetchError, match="unknown file"):
        fetch(["nope.h5"], tmp_path / "d", base)


def test_no_network_fails_clearly(tmp_path):
    base = f"http://127.0.0.1:{_closed_port()}"
    with pytest.raises(FetchError, match="cannot download .*No network"):
        fetch(None, tmp_path / "e", base, timeout=5)
    assert not list((tmp_path / "e").iterdir())


def test_url_from_environment_and_cli(tmp_path, monkeypatch, capsys):
    base = f"http://127.0.0.1:{_closed_port()}"
    monkeypatch.setenv(fetch_mod.URL_ENV, base)
    assert fetch_mod.url_base() == base
    assert fetch_mod.url_base("http://mirror/x/") == "http://mirror/x"
    rc = cli_main(["data", "fetch", "--dest", str(tmp_path / "f"), "--timeout", "5"])
    err = capsys.readouterr().err
    assert rc == 1 and base in err and "cannot download" in err
