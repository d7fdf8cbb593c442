"""The live map in a real browser (Debian's headless Chromium, driven by Playwright): the demo incident is drawn
(sectors, UAV paths with altitude labels, vehicles, hillshade and belief), and the page's Plan button, with an
operator's login, makes the daemon plan anew."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from gcs.service.client import Client, PutItem
from gcs.web.browser import browser_missing, chromium_page, open_map
from tests.integration.conftest import needs_planner, wait_until
from tests.web.conftest import INCIDENT, OPERATOR, VIEWER, Served, acl_config, serve

MISSING = browser_missing()
pytestmark = [
    pytest.mark.skipif(MISSING is not None, reason=f"browser test skipped: {MISSING}"),
    needs_planner,
]


@pytest.fixture(scope="module")
def planned(
    tmp_path_factory: pytest.TempPathFactory, client_of: Callable[[Served], Client], paper_inputs: list[PutItem]
) -> Iterator[tuple[Served, dict[str, Any]]]:
    """The demo incident (the embedded paper scenario's inputs) on a daemon with the map, planned once."""
    tmp = tmp_path_factory.mktemp("browser")
    served = serve(tmp / "data", zenoh_config_file=acl_config(tmp))
    client = client_of(served)
    client.put_many(paper_inputs)
    wait_until(lambda: client.status()["ready"], timeout_s=20.0)
    document = client.plan(time_limit_s=1.0)
    yield served, document
    served.running.stop()


def dataset(page: Any) -> dict[str, str]:
    return dict(page.evaluate("({...document.body.dataset})"))


def test_the_page_draws_sectors_paths_and_vehicles(planned: tuple[Served, dict[str, Any]], tmp_path: Path) -> None:
    served, document = planned
    uavs = [f for f in document["features"] if f["properties"]["kind"] == "uav_path"]
    with chromium_page() as page:
        first_paint_ms = open_map(page, served.url + "/")
        ds = dataset(page)
        assert ds["planId"] == document["properties"]["plan_id"]
        assert (ds["sectorCount"], ds["uavPathCount"], ds["vehicleCount"]) == ("2", str(len(uavs)), "3")
        assert (ds["noflyCount"], ds["lkpCount"], ds["hillshadeCount"], ds["beliefCount"]) == ("2", "1", "1", "1")
        # what Leaflet really put in the DOM, not only what the page counted
        assert page.locator("path.sar-sector").count() == 2
        assert page.locator("path.sar-uav-path").count() == len(uavs)
        assert page.locator("path.sar-vehicle").count() == 3
        assert page.locator(".label-sector").all_inner_texts() == ["Sector A", "Sector B"]
        labels = page.locator(".label-agl").all_inner_texts()
        assert labels and all(t.startswith("uav") and t.endswith(" m") for t in labels)
        for overlay in ("img.sar-hillshade", "img.sar-belief"):
            assert page.locator(overlay).evaluate("img => img.complete && img.naturalWidth > 0")
        assert page.locator("#vehicles tr").count() == 3
        assert page.locator("#pos svg path").count() == 1
        page.screenshot(path=str(tmp_path / "map.png"))
    assert first_paint_ms < 5000.0  # the paper incident on loopback (the wide one is measured by `bench web`)


def test_the_plan_button_needs_an_operator_and_then_plans(planned: tuple[Served, dict[str, Any]]) -> None:
    served, document = planned
    daemon = served.daemon
    before = [p.plan_id for p in daemon.incidents.plans[INCIDENT]]
    with chromium_page() as page:
        open_map(page, served.url + "/")
        page.fill("#user", VIEWER[0])
        page.fill("#password", VIEWER[1])
        page.click("#plan-button")
        page.wait_for_function("document.body.dataset.lastAction === 'plan:403'", timeout=10_000)
        assert "not an operator" in page.inner_text("#operator-text")
        assert [p.plan_id for p in daemon.incidents.plans[INCIDENT]] == before
        page.fill("#user", OPERATOR[0])
        page.fill("#password", OPERATOR[1])
        page.fill("#time-limit", "1")
        page.click("#plan-button")
        page.wait_for_function(
            f"document.body.dataset.planId && document.body.dataset.planId !== {before[-1]!r}", timeout=60_000
        )
        shown = dataset(page)["planId"]
        page.wait_for_function("document.body.dataset.lastAction === 'plan:200'", timeout=10_000)
    plans = [p.plan_id for p in daemon.incidents.plans[INCIDENT]]
    assert plans[:-1] == before and plans[-1] == shown  # the page's request made exactly this new plan
    assert daemon.incidents.plans[INCIDENT][-1].request["time_limit_s"] == 1.0
