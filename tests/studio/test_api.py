"""The studio's routes in-process (Starlette's test client): the token, the host check, upload
limits, ids instead of paths, and one-line messages for bad input. No job is started here."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

with warnings.catch_warnings():  # starlette 1.x prefers httpx2 for its test client; httpx works
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from magnasketch.errors import UserError
from magnasketch.studio.inputs import choice_from_request
from magnasketch.studio.server import Studio, create_app
from magnasketch.studio.workspace import MAX_UPLOAD_BYTES, Workspace

LOCAL = "http://127.0.0.1:8765"


@pytest.fixture
def studio(tmp_path: Path) -> Studio:
    return Studio(tmp_path / "work")


@pytest.fixture
def client(studio: Studio) -> TestClient:
    return TestClient(create_app(studio), base_url=LOCAL)


def auth(studio: Studio) -> dict[str, str]:
    return {"X-Studio-Token": studio.token}


def test_state_changing_requests_need_the_token(client: TestClient, studio: Studio) -> None:
    for path in ("/api/land", "/api/preview", "/api/upload", "/api/fly", "/api/rehearse"):
        r = client.post(path, content=b"{}")
        assert r.status_code == 403 and "token" in r.json()["error"], path
        r = client.post(path + f"?token={studio.token}", content=b"{}")  # a POST needs the header
        assert r.status_code == 403, path
        r = client.post(path, content=b"{}", headers={"X-Studio-Token": studio.token + "x"})
        assert r.status_code == 403, path
    assert not any((studio.work / "uploads").iterdir())
    assert client.post("/api/land", headers=auth(studio)).json() == {"message": "nothing is flying"}


def test_reads_take_the_token_in_the_query_and_the_page_carries_it(
    client: TestClient, studio: Studio
) -> None:
    assert client.get("/api/state").status_code == 403
    assert client.get(f"/api/state?token={studio.token}").status_code == 200
    page = client.get("/")
    assert page.status_code == 200 and studio.token in page.text
    assert "default-src 'self'" in page.headers["content-security-policy"]


def test_loopback_studio_refuses_other_host_names(studio: Studio) -> None:
    """DNS rebinding: a page on evil.example resolving to 127.0.0.1 gets nothing."""
    c = TestClient(create_app(studio), base_url="http://evil.example:8765")
    assert c.get("/").status_code == 403
    assert c.post("/api/land", headers=auth(studio)).status_code == 403


def test_other_hosts_need_the_token_even_for_the_page(tmp_path: Path) -> None:
    s = Studio(tmp_path / "w", host="0.0.0.0")
    c = TestClient(create_app(s), base_url="http://192.168.1.20:8765")
    assert c.get("/").status_code == 403
    assert s.token not in c.get("/").text
    assert c.get(f"/?token={s.token}").status_code == 200


def test_uploads_are_limited_and_named_by_their_bytes(client: TestClient, studio: Studio) -> None:
    h = auth(studio)
    big = client.post("/api/upload", content=b"x" * (MAX_UPLOAD_BYTES + 1),
                      headers={**h, "X-Filename": "big.svg"})  # fmt: skip
    assert big.status_code == 400 and "MB" in big.json()["error"]
    odd = client.post("/api/upload", content=b"MZ", headers={**h, "X-Filename": "run.exe"})
    assert odd.status_code == 400 and "unknown file type" in odd.json()["error"]
    ok = client.post("/api/upload", content=b"<svg/>", headers={**h, "X-Filename": "../../a.svg"})
    name = ok.json()["upload"]
    assert ok.status_code == 200 and (studio.work / "uploads" / name).is_file()
    assert "/" not in name and ".." not in name
    assert not (studio.work.parent / "a.svg").exists()


@pytest.mark.parametrize("name", ["../settings.toml", "..%2F..%2Fetc%2Fpasswd", "passwd",
                                  "%2e%2e/uploads"])  # fmt: skip
def test_no_path_from_the_page_leaves_the_work_folder(
    client: TestClient, studio: Studio, name: str
) -> None:
    (studio.work / "drawings" / "0123456789abcdef").mkdir(parents=True)
    r = client.get(f"/api/drawing/0123456789abcdef/{name}?token={studio.token}")
    assert r.status_code in (400, 404)
    r = client.get(f"/api/drawing/..%2F..%2F/strokes.svg?token={studio.token}")
    assert r.status_code in (400, 404)


def test_strokes_svg_goes_out_as_a_download_never_as_svg(client: TestClient, studio: Studio) -> None:
    d = studio.work / "drawings" / "0123456789abcdef"
    d.mkdir(parents=True)
    (d / "strokes.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>")
    r = client.get(f"/api/drawing/0123456789abcdef/strokes.svg?token={studio.token}")
    assert r.status_code == 200 and "svg" not in r.headers["content-type"]
    assert r.headers["content-disposition"].startswith("attachment")


@pytest.mark.parametrize(("body", "words"), [
    ({}, "choose an input"),
    ({"source": {"kind": "shape", "value": "circle;rm -rf"}}, "unknown shape"),
    ({"source": {"kind": "text", "value": "x" * 500}}, "at most"),
    ({"source": {"kind": "example", "value": "../../etc/passwd"}}, "unknown example"),
    ({"source": {"kind": "upload", "value": "/etc/passwd"}}, "unknown upload"),
    ({"source": {"kind": "shape", "value": "circle"}, "options": {"speed": "fast"}}, "number"),
    ({"source": {"kind": "shape", "value": "circle"}, "options": {"fit": "huge"}}, "fit"),
])  # fmt: skip
def test_bad_choices_are_one_line(client: TestClient, studio: Studio, body: dict, words: str) -> None:
    r = client.post("/api/preview", json=body, headers=auth(studio))
    assert r.status_code == 400
    msg = r.json()["error"]
    assert words in msg and "\n" not in msg and "Traceback" not in msg


def test_flying_needs_checks_and_a_known_drawing(client: TestClient, studio: Studio) -> None:
    r = client.post("/api/fly", json={"drawing": "0123456789abcdef", "uri": "udp://127.0.0.1:1"},
                    headers=auth(studio))  # fmt: skip
    assert r.status_code == 400 and "preview it first" in r.json()["error"]
    r = client.post("/api/checks", json={"drawing": "x; rm", "uri": "sim://"}, headers=auth(studio))
    assert r.status_code == 400


def test_speed_goes_into_the_settings_the_cli_reads(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text('[sim]\nnoise = "none"\n')
    ws = Workspace(tmp_path / "w")
    c = choice_from_request({"source": {"kind": "text", "value": "Hi"},
                             "options": {"speed": "0.05", "fit": "contain", "rotate": "90"}},
                            ws, base, None)  # fmt: skip
    (tmp_path / "s.toml").write_text(c.settings)
    cfg = c.config(tmp_path / "s.toml")
    assert cfg.planning.speed_mps == 0.05 and cfg.sim.noise == "none"
    assert cfg.drawing.fit == "contain" and cfg.drawing.rotate_deg == 90
    args = c.cli_args(tmp_path / "s.toml", tmp_path / "o")
    assert args[:2] == ["draw", "text:Hi"] and "--fit" in args and "--rotate" in args
    with pytest.raises(UserError, match="speed"):
        choice_from_request({"source": {"kind": "text", "value": "Hi"},
                             "options": {"speed": "-1"}}, ws, None, None)  # fmt: skip


def test_a_refused_flight_leaves_no_flight_folder(client: TestClient, studio: Studio) -> None:
    """Fly without checks: refused in one line, and no empty flights/NNN/ is made."""
    r = client.post("/api/preview", json={"source": {"kind": "shape", "value": "circle"}},
                    headers=auth(studio))  # fmt: skip
    assert r.status_code == 200, r.text
    d = r.json()["drawing"]
    r = client.post("/api/fly", json={"drawing": d, "uri": "udp://127.0.0.1:19850"},
                    headers=auth(studio))  # fmt: skip
    assert r.status_code == 400 and "pre-flight checks" in r.json()["error"]
    assert not (studio.work / "drawings" / d / "flights").exists()
    if studio.previewer is not None:
        studio.previewer.close()
