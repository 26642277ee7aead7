"""`autograsp review`: the token, the folder jail, the reject/keep API over real HTTP, and a real browser."""

from __future__ import annotations

import http.client
import json
import shutil
import threading
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest

from autograsp.io.rejects import DEFAULT_REASON, read_rejects, write_rejects
from autograsp.report.review import COOKIE, make_server, safe_path
from autograsp.report.viz import write_qa_page

PAIRS = ["train/pile00/0001", "train/pile00/0002", "test/pile00/0003"]
TOKEN = "test-token-abc"


@pytest.fixture()
def site(tmp_path):
    """A QA page written by the real write_qa_page (3 cards, thumbnails), a rejects csv, a running server."""
    rng = np.random.default_rng(0)
    items = [
        dict(
            pair_id=p,
            keep=i != 1,
            reasons="" if i != 1 else "camera_moved",
            info=f"area {100 * i} px",
            thumb=rng.integers(0, 255, (30, 40, 3), dtype=np.uint8),
        )
        for i, p in enumerate(PAIRS)
    ]
    report = tmp_path / "reports" / "qa"
    write_qa_page(report, items)
    secret = tmp_path / "secret.txt"
    secret.write_text("outside the report folder")
    (report / "leak.txt").symlink_to(secret)
    (report / "inner.png").symlink_to(report / "thumbs" / "train_pile00_0001.png")
    csv = tmp_path / "qa" / "rejects.csv"
    write_rejects(csv, {"train/pile00/0002": "already, rejected"})
    srv, url = make_server(report, csv, PAIRS, port=0, token=TOKEN)
    # shutdown() waits for serve_forever's next poll: 0.5 s by default, per test
    t = threading.Thread(target=srv.serve_forever, kwargs=dict(poll_interval=0.01), daemon=True)
    t.start()
    base = url.split("/?")[0]
    yield dict(srv=srv, url=url, base=base, csv=csv, report=report)
    srv.shutdown()
    srv.server_close()
    t.join()


def raw_get(base: str, target: str, headers: dict | None = None) -> tuple[int, bytes, http.client.HTTPMessage]:
    """GET with the request target sent exactly as given (no client-side normalisation of '..')."""
    u = urlsplit(base)
    conn = http.client.HTTPConnection(u.hostname, u.port)
    try:
        conn.request("GET", target, headers=headers or {})
        r = conn.getresponse()
        return r.status, r.read(), r.headers
    finally:
        conn.close()


def post(base: str, path: str, body, token: str | None = TOKEN, ctype: str = "application/json"):
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    url = base + path + (f"?token={token}" if token else "")
    req = urllib.request.Request(url, data=data, method="POST", headers={"Content-Type": ctype})
    try:
        with urllib.request.urlopen(req) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_url_is_loopback_with_token(site):
    u = urlsplit(site["url"])
    assert u.hostname == "127.0.0.1" and u.port == site["srv"].server_address[1] and u.query == f"token={TOKEN}"


def test_token_required(site):
    b = site["base"]
    for target in (
        "/",
        "/index.html",
        "/thumbs/train_pile00_0001.png",
        "/api/rejects",
        "/_review/review.js",
        "/?token=wrong",
        "/?token=",
    ):
        status, body, _ = raw_get(b, target)
        assert status == 403, target
        assert b"<figure" not in body
    status, _, _ = raw_get(b, "/", {"Cookie": f"{COOKIE}=wrong"})
    assert status == 403
    assert post(b, "/api/reject", {"pair_id": PAIRS[0], "reason": "x"}, token=None)[0] == 403
    assert post(b, "/api/reject", {"pair_id": PAIRS[0], "reason": "x"}, token="wrong")[0] == 403
    assert read_rejects(site["csv"]) == {"train/pile00/0002": "already, rejected"}


def test_page_served_with_review_ui_and_cookie_then_cookie_alone_works(site):
    with urllib.request.urlopen(site["url"]) as r:
        page = r.read().decode()
        cookie = r.headers["Set-Cookie"]
    assert page.count("<figure") == len(PAIRS) and "train/pile00/0002" in page
    assert '<script src="/_review/review.js" defer></script>' in page
    assert cookie.startswith(f"{COOKIE}={TOKEN};") and "HttpOnly" in cookie and "SameSite=Strict" in cookie
    jar = {"Cookie": f"{COOKIE}={TOKEN}"}
    status, png, headers = raw_get(site["base"], "/thumbs/train_pile00_0001.png", jar)
    assert status == 200 and headers["Content-Type"] == "image/png" and png[:8] == b"\x89PNG\r\n\x1a\n"
    assert png == (site["report"] / "thumbs" / "train_pile00_0001.png").read_bytes()
    status, js, _ = raw_get(site["base"], "/_review/review.js", jar)
    assert status == 200 and b"/api/reject" in js
    status, body, _ = raw_get(site["base"], "/api/rejects", jar)
    assert status == 200
    assert json.loads(body) == {"rejects": [{"pair_id": "train/pile00/0002", "reason": "already, rejected"}]}


@pytest.mark.parametrize(
    "target",
    [
        "/../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/%2E%2E/%2E%2E/etc/passwd",
        "/thumbs/../../secret.txt",
        "/thumbs/%2e%2e/%2e%2e/secret.txt",
        "/..%2f..%2fsecret.txt",
        "/%252e%252e/secret.txt",
        "//etc/passwd",
        "/etc/passwd",
        "/leak.txt",
        "/thumbs",
        "/thumbs/",
        "/nope.html",
        "/%00index.html",
        "/..\\secret.txt",
        "/%ff",
    ],
)
def test_nothing_outside_the_folder(site, target):
    sep = "&" if "?" in target else "?"
    status, body, _ = raw_get(site["base"], f"{target}{sep}token={TOKEN}")
    assert status == 404, target
    assert b"outside the report folder" not in body and b"root:" not in body


def test_symlink_inside_the_folder_is_served(site):
    status, png, _ = raw_get(site["base"], f"/inner.png?token={TOKEN}")
    assert status == 200 and png[:4] == b"\x89PNG"


def test_safe_path_unit(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "b.png").write_bytes(b"x")
    root = tmp_path.resolve()
    assert safe_path(root, "/a/b.png") == root / "a" / "b.png"
    assert safe_path(root, "/a/./b.png") == root / "a" / "b.png"
    assert safe_path(root, "/a%2Fb.png") == root / "a" / "b.png"
    assert safe_path(root, "/a/../a/b.png") is None
    assert safe_path(root, "/a") is None
    assert safe_path(root, "/") is None  # no index.html here


def test_reject_with_comma_then_keep(site):
    b, csv = site["base"], site["csv"]
    status, out = post(b, "/api/reject", {"pair_id": PAIRS[0], "reason": "two logs, one mask"})
    assert status == 200
    expect = {"train/pile00/0001": "two logs, one mask", "train/pile00/0002": "already, rejected"}
    assert read_rejects(csv) == expect
    assert out["rejects"] == [dict(pair_id=p, reason=r) for p, r in sorted(expect.items())]
    status, _ = post(b, "/api/reject", {"pair_id": PAIRS[2], "reason": "  "})
    assert status == 200 and read_rejects(csv)["test/pile00/0003"] == DEFAULT_REASON
    status, out = post(b, "/api/keep", {"pair_id": "train/pile00/0002"})
    assert status == 200
    assert read_rejects(csv) == {"train/pile00/0001": "two logs, one mask", "test/pile00/0003": DEFAULT_REASON}
    assert post(b, "/api/keep", {"pair_id": "train/pile00/0002"})[0] == 200  # keeping a kept pair: no-op
    assert sorted(p.name for p in csv.parent.iterdir()) == ["rejects.csv"]


@pytest.mark.parametrize(
    "body, status",
    [
        ({"pair_id": "train/pile00/9999", "reason": "x"}, 400),
        ({"pair_id": "../../etc", "reason": "x"}, 400),
        ({"reason": "x"}, 400),
        ({"pair_id": PAIRS[0], "reason": "two\nlines"}, 400),
        ({"pair_id": PAIRS[0], "reason": "bell\x07"}, 400),
        ({"pair_id": PAIRS[0], "reason": "x" * 201}, 400),
        ({"pair_id": PAIRS[0], "reason": 5}, 400),
        ([PAIRS[0]], 400),
        (b"{not json", 400),
    ],
)
def test_bad_requests_change_nothing(site, body, status):
    before = site["csv"].read_bytes()
    code, out = post(site["base"], "/api/reject", body)
    assert code == status and out["error"]
    assert site["csv"].read_bytes() == before


def test_keep_unknown_id_and_form_posts_refused(site):
    before = site["csv"].read_bytes()
    assert post(site["base"], "/api/keep", {"pair_id": "nope"})[0] == 400
    code, _ = post(
        site["base"], "/api/reject", b"pair_id=train/pile00/0001&reason=x", ctype="application/x-www-form-urlencoded"
    )
    assert code == 415
    assert post(site["base"], "/api/other", {"pair_id": PAIRS[0]})[0] == 404
    assert site["csv"].read_bytes() == before


def test_broken_csv_on_disk_is_reported_not_overwritten(site):
    site["csv"].write_text("pair_id,reason\ntrain/pile00/0001,too dark, blurred\n")
    before = site["csv"].read_bytes()
    code, out = post(site["base"], "/api/reject", {"pair_id": PAIRS[2], "reason": "x"})
    assert code == 500 and "rejects.csv:2" in out["error"]
    assert site["csv"].read_bytes() == before


def test_missing_page_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="index.html"):
        make_server(tmp_path, tmp_path / "r.csv", PAIRS)


def test_random_token_when_none_given(tmp_path):
    (tmp_path / "index.html").write_text("<p>x</p>")
    urls = []
    for _ in range(2):
        srv, url = make_server(tmp_path, tmp_path / "r.csv", PAIRS)
        srv.server_close()
        urls.append(url)
    tokens = [u.split("token=")[1] for u in urls]
    assert tokens[0] != tokens[1] and min(len(t) for t in tokens) >= 40


CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")


def test_browser_reject_and_keep(site):
    """Headless Chromium: type a reason with a comma, click Reject, then Keep on another card."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium not installed (make test-browser)")
    if not (CHROMIUM.is_file() and CHROMEDRIVER.is_file() and shutil.which(str(CHROMIUM))):
        pytest.skip(f"{CHROMIUM} or {CHROMEDRIVER} missing (make test-browser installs them)")
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=webdriver.ChromeService(executable_path=str(CHROMEDRIVER)), options=opts)
    try:
        drv.get(site["url"])
        wait = WebDriverWait(drv, 30)
        wait.until(
            lambda d: (
                "already, rejected"
                in d.find_element(By.CSS_SELECTOR, 'span.state[data-pair-id="train/pile00/0002"]').text
            )
        )
        box = drv.find_element(By.CSS_SELECTOR, 'input.reason[data-pair-id="train/pile00/0001"]')
        box.send_keys("two logs, one mask")
        drv.find_element(By.CSS_SELECTOR, 'button.reject[data-pair-id="train/pile00/0001"]').click()
        wait.until(
            lambda d: (
                "two logs, one mask"
                in d.find_element(By.CSS_SELECTOR, 'span.state[data-pair-id="train/pile00/0001"]').text
            )
        )
        assert read_rejects(site["csv"]) == {
            "train/pile00/0001": "two logs, one mask",
            "train/pile00/0002": "already, rejected",
        }
        drv.find_element(By.CSS_SELECTOR, 'button.keep[data-pair-id="train/pile00/0002"]').click()
        wait.until(lambda d: d.find_element(By.CSS_SELECTOR, 'span.state[data-pair-id="train/pile00/0002"]').text == "")
        assert read_rejects(site["csv"]) == {"train/pile00/0001": "two logs, one mask"}
        # the thumbnails load through the cookie the first visit set
        assert drv.execute_script("return [...document.images].every(i => i.complete && i.naturalWidth > 0)")
        assert not [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
    finally:
        drv.quit()


def test_cli_review_reads_pairs_warns_unknown_and_serves(tmp_path, monkeypatch):
    import pandas as pd
    from typer.testing import CliRunner

    import autograsp.report.review
    from autograsp.cli import app
    from autograsp.io.tables import write_table

    runner = CliRunner()
    res = runner.invoke(app, ["review", "--pairs", str(tmp_path / "none.parquet"), "--no-browser"])
    assert res.exit_code == 2 and "none.parquet" in res.output

    table = tmp_path / "qa.parquet"
    write_table(table, pd.DataFrame(dict(pair_id=PAIRS, keep=[True, False, True], reasons=["", "x", ""])))
    csv = tmp_path / "rejects.csv"
    write_rejects(csv, {"train/gone/0007": "stale"})
    seen = {}

    def fake_serve(report_dir, rejects_csv, known_pair_ids, host, port, open_browser, echo):
        seen.update(report_dir=report_dir, known=list(known_pair_ids), host=host, port=port, browser=open_browser)
        echo("run `dvc repro` to apply")

    monkeypatch.setattr(autograsp.report.review, "serve", fake_serve)
    res = runner.invoke(
        app,
        [
            "review",
            "--pairs",
            str(table),
            "--rejects",
            str(csv),
            "--reports",
            str(tmp_path),
            "--port",
            "0",
            "--no-browser",
        ],
    )
    assert res.exit_code == 0, res.output
    assert seen == dict(report_dir=tmp_path, known=PAIRS, host="127.0.0.1", port=0, browser=False)
    assert "lists train/gone/0007, which is not in" in res.output and "dvc repro" in res.output
