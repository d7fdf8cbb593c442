// sar-gcs live map: a thin page over the daemon's GeoJSON, PNG and event-stream API (docs/web.md).
"use strict";
(function () {
  const UAV_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b"];
  const LINK_COLOURS = { up: "#2ecc71", down: "#e74c3c", unknown: "#95a5a6" };
  const state = {
    incident: null, revision: null, planId: null, counts: {}, firstPaintMs: null, layersDrawn: 0,
    lastEvent: null, events: 0, overlaysKey: null,
  };
  window.sarMap = state;
  const $ = (id) => document.getElementById(id);
  const map = L.map("map", { zoomSnap: 0.25, preferCanvas: false, attributionControl: false });
  map.setView([0, 0], 2);  // replaced by the incident's bounds once its layers arrive
  L.control.scale({ imperial: false }).addTo(map);
  const groups = {};
  for (const name of ["sector", "nofly", "searcher_path", "track", "uav_path", "clue", "lkp", "vehicle"]) {
    groups[name] = L.layerGroup().addTo(map);
  }
  let hillshade = null, belief = null, fitted = false;

  function colourOf(uavId) {
    const n = parseInt(String(uavId).replace(/\D+/g, ""), 10);
    return UAV_COLOURS[(isNaN(n) ? String(uavId).length : n - 1) % UAV_COLOURS.length];
  }
  const fmt = (v, d = 0) => (v === null || v === undefined ? "n/a" : Number(v).toFixed(d));
  const ll = (c) => [c[1], c[0]];

  async function getJson(path) {
    const early = window.sarEarly, name = path.split("/").pop();
    if (early && early[name] && path === `/api/${early.incident}/${name}`) {  // asked for by the page's head
      const reply = early[name];
      delete early[name];
      return reply;
    }
    const r = await fetch(path, { cache: "no-store" });
    if (!r.ok) throw new Error(`${path}: HTTP ${r.status}`);
    return r.json();
  }

  function setCount(name, n) {
    state.counts[name] = n;
    document.body.dataset[name.replace(/_(.)/g, (_, c) => c.toUpperCase()) + "Count"] = String(n);
  }

  function drawSector(f) {
    const p = f.properties;
    const poly = L.polygon(f.geometry.coordinates[0].map(ll), {
      color: p.active ? "#a07a10" : "#8a8a8a", weight: 2, fillColor: "#f2c14e", fillOpacity: p.active ? 0.18 : 0.06,
      dashArray: p.active ? null : "4 4", className: "sar-sector",
    });
    poly.bindTooltip(`${p.title || p.sector_id}`, { permanent: true, direction: "center", className: "label-sector" });
    poly.bindPopup(`<b>${p.title}</b> (${p.sector_id})<br>${p.status}, ${p.searcher_count} searchers`);
    return poly;
  }

  function drawUavPath(f) {
    const p = f.properties, colour = colourOf(p.uav_id), pts = f.geometry.coordinates.map(ll);
    const agl = p.alt_agl_m || [];
    const group = L.featureGroup();
    const line = L.polyline(pts, { color: colour, weight: 3, opacity: 0.95, className: "sar-uav-path" });
    const lo = agl.length ? Math.min(...agl) : null, hi = agl.length ? Math.max(...agl) : null;
    line.bindTooltip(`${p.uav_id}: ${fmt(lo)}-${fmt(hi)} m AGL, ${fmt(p.length_m / 1000, 2)} km, ` +
      `sortie ${fmt(p.sortie_time_s / 60, 1)} min`, { sticky: true });
    line.addTo(group);
    const step = Math.max(1, Math.floor(pts.length / 3));
    for (let i = step; i < pts.length - 1; i += step) {
      if (agl.length) {
        L.tooltip({ permanent: true, direction: "right", className: "label-agl", offset: [4, 0] })
          .setLatLng(pts[i]).setContent(`${p.uav_id} ${fmt(agl[i])} m`).addTo(group);
      }
    }
    L.circleMarker(pts[0], { radius: 4, color: colour, fillOpacity: 1 }).bindTooltip(`${p.uav_id} launch`).addTo(group);
    return group;
  }

  function drawVehicle(v) {
    const link = (v.link && v.link.state) || "unknown";
    const m = L.circleMarker(ll(v.position), {
      radius: 7, color: "#fff", weight: 2, fillColor: LINK_COLOURS[link] || LINK_COLOURS.unknown, fillOpacity: 1,
      className: "sar-vehicle",
    });
    const t = v.telemetry || {};
    const extra = [
      t.alt_rel_m !== undefined && t.alt_rel_m !== null ? `${fmt(t.alt_rel_m)} m rel` : "",
      t.battery_fraction !== undefined && t.battery_fraction !== null ? `battery ${fmt(t.battery_fraction * 100)} %` : "",
      t.mission_total ? `item ${t.mission_current}/${t.mission_total}` : "",
      t.flight_mode || "",
    ].filter(Boolean).join(", ");
    m.bindTooltip(`${v.uav_id} (${v.autopilot}): link ${link}` +
      (v.position_source === "launch" ? ", at its launch point" : "") + (extra ? `, ${extra}` : ""));
    return m;
  }

  function drawFeature(f) {
    const p = f.properties, g = f.geometry;
    switch (p.layer) {
      case "sector": return drawSector(f);
      case "nofly": return L.circle(ll(g.coordinates), { radius: p.radius_m, color: "#c0392b", weight: 2,
        fillOpacity: 0.25, className: "sar-nofly" }).bindTooltip(`no-fly ${p.zone_id} (${fmt(p.radius_m)} m)`);
      case "lkp": return L.circleMarker(ll(g.coordinates), { radius: 7, color: "#fff", weight: 2, fillColor: "#111",
        fillOpacity: 1, className: "sar-lkp" }).bindTooltip("LKP", { permanent: true, direction: "top" });
      case "uav_path": return drawUavPath(f);
      case "searcher_path": return L.polyline(g.coordinates.map(ll), { color: "#6c3483", weight: 1.5, opacity: 0.7,
        dashArray: "5 5", className: "sar-searcher-path" }).bindTooltip(`searcher ${p.searcher_id} (${p.sector_id})`);
      case "track": return (g.type === "Point" ? L.circleMarker(ll(g.coordinates), { radius: 3 })
        : L.polyline(g.coordinates.map(ll), { color: "#8e5b2b", weight: 2.5, className: "sar-track" }))
        .bindTooltip(`${p.kind} track ${p.track_id}, last ${p.last_utc}`);
      case "clue": return L.circleMarker(ll(g.coordinates), { radius: 6, color: "#e67e22", fillOpacity: 0.8 })
        .bindTooltip(`clue ${p.clue_id}: ${p.kind}`);
      default: return null;
    }
  }

  function drawVehicles(vehicles) {
    groups.vehicle.clearLayers();
    let n = 0;
    for (const v of vehicles) if (v.position) { drawVehicle(v).addTo(groups.vehicle); n += 1; }
    setCount("vehicle", n);
    const body = $("vehicles").tBodies[0];
    body.innerHTML = "";
    for (const v of vehicles) {
      const link = (v.link && v.link.state) || "unknown";
      const up = v.link && v.link.upload_ok !== undefined ? (v.link.upload_ok ? "uploaded" : "upload failed") : "";
      const row = body.insertRow();
      row.dataset.uav = v.uav_id;
      row.innerHTML = `<td><span class="dot" style="background:${LINK_COLOURS[link]}"></span>${v.uav_id}</td>` +
        `<td>${v.autopilot}</td><td>link ${link}</td><td>${up}</td>`;
    }
  }

  async function refreshLayers() {
    const doc = await getJson(`/api/${state.incident}/layers`);
    // the vehicles are drawn from their own stream ("vehicles" events): a layers refresh keeps them
    for (const [name, g] of Object.entries(groups)) if (name !== "vehicle") g.clearLayers();
    const counts = {};
    for (const f of doc.features) {
      const layer = f.properties.layer;
      if (layer === "vehicle") continue;
      const drawn = drawFeature(f);
      if (drawn) { drawn.addTo(groups[layer]); counts[layer] = (counts[layer] || 0) + 1; }
    }
    for (const name of Object.keys(groups)) if (name !== "vehicle") setCount(name, counts[name] || 0);
    state.revision = doc.properties.revision;
    state.planId = doc.properties.plan ? doc.properties.plan.plan_id : null;
    document.body.dataset.revision = String(state.revision);
    document.body.dataset.planId = state.planId || "";
    showSummary(doc.properties);
    if (!fitted) {
      const all = L.featureGroup(Object.values(groups).flatMap((g) => g.getLayers()));
      if (all.getLayers().length) { map.fitBounds(all.getBounds().pad(0.08)); fitted = true; }
    }
    state.layersDrawn += 1;
  }

  function showSummary(props) {
    const p = props.plan;
    $("summary").innerHTML = `<div>incident <b>${props.incident}</b>, inputs revision ${props.revision}</div>` +
      (p ? `<div>latest plan <b>${p.plan_id}</b>: risk ${fmt(p.risk_pct_of_no_uav, 1)} % of no-UAV, ` +
        `${p.uav_ids.length} UAVs, ${fmt(p.planning_time_s, 1)} s${p.stopped_early ? " (stopped early)" : ""}</div>`
        : "<div>no plan yet</div>");
  }

  function loadImage(url) {
    return new Promise((resolve) => { const img = new Image(); img.onload = img.onerror = () => resolve(); img.src = url; });
  }

  async function refreshOverlays() {
    const o = await getJson(`/api/${state.incident}/overlays`);
    const waits = [];
    if (o.hillshade.available) {
      if (!hillshade || hillshade._url !== o.hillshade.url) {
        if (hillshade) hillshade.remove();
        hillshade = L.imageOverlay(o.hillshade.url, o.hillshade.bounds, { opacity: 1, className: "sar-hillshade" })
          .addTo(map).bringToBack();
        waits.push(loadImage(o.hillshade.url));
        if (!fitted) { map.fitBounds(o.hillshade.bounds); fitted = true; }
      }
      const lg = o.hillshade.legend;
      $("terrain-legend").textContent = `hillshade of the DEM, ${fmt(lg.min_amsl_m)}-${fmt(lg.max_amsl_m)} m AMSL`;
    } else {
      $("terrain-legend").textContent = `no hillshade: ${o.hillshade.note}`;
    }
    if (o.belief.available) {
      if (!belief || belief._url !== o.belief.url) {
        if (belief) belief.remove();
        belief = L.imageOverlay(o.belief.url, o.belief.bounds, { opacity: 0.85, className: "sar-belief" }).addTo(map);
        if (hillshade) hillshade.bringToBack();
        waits.push(loadImage(o.belief.url));
      }
      const lg = o.belief.legend;
      $("belief-legend").innerHTML = `<i class="sw" style="background:linear-gradient(90deg,#320a5e,#bc3754,#fcffa4);` +
        `border-color:#999;width:40px"></i>belief: ${lg.source}; peak ${fmt(lg.peak_per_cell * 100, 3)} % per ` +
        `${fmt(lg.cell_m)} m cell, ${fmt(lg.outside_mass * 100, 1)} % outside the grid`;
    } else {
      if (belief) { belief.remove(); belief = null; }
      $("belief-legend").textContent = `belief: not shown (${o.belief.note})`;
    }
    setCount("hillshade", o.hillshade.available ? 1 : 0);
    setCount("belief", o.belief.available ? 1 : 0);
    await Promise.all(waits);
  }

  async function refreshPos() {
    const c = await getJson(`/api/${state.incident}/pos`);
    const box = $("pos");
    if (!c.available) { box.innerHTML = `<span class="small">${c.note || "no UAV path"}</span>`; setCount("pos", 0); return; }
    const w = 300, h = 110, m = { l: 34, r: 6, t: 6, b: 18 };
    const tmax = Math.max(1, c.times_s[c.times_s.length - 1]), pmax = Math.max(0.01, ...c.pos) * 1.1;
    const x = (t) => m.l + (t / tmax) * (w - m.l - m.r), y = (p) => h - m.b - (p / pmax) * (h - m.t - m.b);
    const path = c.times_s.map((t, i) => `${i ? "L" : "M"}${x(t).toFixed(1)},${y(c.pos[i]).toFixed(1)}`).join("");
    box.innerHTML = `<svg viewBox="0 0 ${w} ${h}" data-points="${c.pos.length}">` +
      `<line x1="${m.l}" y1="${h - m.b}" x2="${w - m.r}" y2="${h - m.b}" stroke="#999"/>` +
      `<line x1="${m.l}" y1="${m.t}" x2="${m.l}" y2="${h - m.b}" stroke="#999"/>` +
      `<path d="${path}" fill="none" stroke="#2e86de" stroke-width="2"/>` +
      `<text x="${m.l - 3}" y="${y(pmax / 1.1) + 3}" text-anchor="end">${fmt((pmax / 1.1) * 100, 1)}%</text>` +
      `<text x="${m.l - 3}" y="${h - m.b}" text-anchor="end">0</text>` +
      `<text x="${w - m.r}" y="${h - 4}" text-anchor="end">${fmt(tmax / 60, 0)} min</text>` +
      `<text x="${m.l + 4}" y="${m.t + 9}">POS ${fmt(c.final_pos * 100, 1)} % at the end</text></svg>` +
      `<div class="small">${c.basis}</div>`;
    setCount("pos", 1);
  }

  function showPlanProgress(p) {
    if (!p) return;
    const frac = p.state === "done" ? 1 : p.state === "running" ? (p.fraction || 0) : 0;
    $("plan-bar").style.width = `${Math.round(frac * 100)}%`;
    $("plan-text").textContent = `${p.plan_id}: ${p.state}` + (p.stage ? ` (${p.stage})` : "") +
      (p.state === "failed" ? `: ${p.message}` : "") + (p.auto ? ", automatic" : "");
    document.body.dataset.planState = p.state;
  }

  function showUploadProgress(u) {
    if (!u) return;
    if (u.state === "running") {
      $("upload-bar").style.width = `${Math.round((u.fraction || 0) * 100)}%`;
      $("upload-text").textContent = `${u.plan_id}: ${u.uav_id} ${u.stage}`;
    } else {
      $("upload-bar").style.width = "100%";
      const res = u.results ? Object.entries(u.results).map(([k, r]) => `${k} ${r.ok ? "ok" : "failed"}`).join(", ") : "";
      $("upload-text").textContent = `${u.plan_id}: ${u.state}` + (res ? ` (${res})` : "") + (u.message ? `: ${u.message}` : "");
    }
    document.body.dataset.uploadState = u.state;
  }

  async function refreshState() {
    const s = await getJson(`/api/${state.incident}/state`);
    drawVehicles(s.vehicles);
    showPlanProgress(s.plan_progress);
    showUploadProgress(s.upload_progress);
    $("login").style.display = s.operator_login ? "" : "none";
    if (s.open_operator) $("operator-text").textContent = "no credentials configured: buttons open (development)";
    if (!s.operator_login && !s.open_operator) {
      $("operator-text").textContent = "Plan and Upload are off: no operator credentials are configured " +
        "([zenoh] config_file or [http] credentials_file)";
      $("plan-button").disabled = $("upload-button").disabled = true;
    }
  }

  async function refreshAll() {
    await Promise.all([refreshLayers(), refreshOverlays(), refreshPos(), refreshState()]);
  }

  function listen() {
    const es = new EventSource(`/api/${state.incident}/events`);
    es.onopen = () => { $("live").textContent = "live"; $("live").className = "badge on"; };
    es.onerror = () => { $("live").textContent = "reconnecting"; $("live").className = "badge off"; };
    const seen = (e) => { state.events += 1; state.lastEvent = JSON.parse(e.data); return state.lastEvent; };
    // a reconnect after a gap: fetch everything again if anything changed meanwhile
    es.addEventListener("hello", (e) => {
      const d = seen(e);
      if (state.revision !== null && d.revision !== state.revision) refreshAll();
    });
    es.addEventListener("resync", (e) => { seen(e); refreshAll(); });
    es.addEventListener("inputs", (e) => { seen(e); refreshLayers(); });
    es.addEventListener("prepared", (e) => { seen(e); refreshOverlays(); });
    es.addEventListener("belief", (e) => { seen(e); refreshOverlays(); });
    es.addEventListener("plan", (e) => {
      const d = seen(e);
      showPlanProgress(d);
      if (d.state === "done") { refreshLayers(); refreshOverlays(); refreshPos(); }
    });
    es.addEventListener("upload", (e) => { const d = seen(e); showUploadProgress(d); });
    es.addEventListener("vehicles", (e) => { const d = seen(e); drawVehicles(d.vehicles); });
  }

  async function operator(path, body) {
    const headers = { "Content-Type": "application/json", "X-Requested-With": "sar-gcs-map" };
    const user = $("user").value, password = $("password").value;
    if (user) headers.Authorization = "Basic " + btoa(`${user}:${password}`);
    $("operator-text").textContent = `${path} ...`;
    try {
      const r = await fetch(`/api/${state.incident}/${path}`, { method: "POST", headers, body: JSON.stringify(body) });
      const reply = await r.json();
      $("operator-text").textContent = r.ok ? `${path}: ${reply.plan_id} done`
        : `${path} refused (HTTP ${r.status}, ${reply.code}): ${reply.message}`;
      document.body.dataset.lastAction = `${path}:${r.status}`;
    } catch (err) {
      $("operator-text").textContent = `${path} failed: ${err}`;
    }
  }

  $("plan-button").addEventListener("click", () => {
    const limit = parseFloat($("time-limit").value);
    operator("plan", isNaN(limit) ? {} : { time_limit_s: limit });
  });
  $("upload-button").addEventListener("click", () => operator("upload", { plan_id: "latest" }));

  async function main() {
    const want = new URLSearchParams(location.search).get("incident");
    const served = (document.body.dataset.incidents || "").split(",").filter(Boolean);
    state.incident = want || served[0] || (await getJson("/api/incidents")).incidents[0];
    $("title").textContent = `sar-gcs: ${state.incident}`;
    document.title = `sar-gcs map: ${state.incident}`;
    listen();
    await refreshAll();
    state.firstPaintMs = performance.now();  // ms since the navigation started: every layer and overlay drawn
    document.body.dataset.ready = "true";
  }
  main().catch((err) => { $("summary").textContent = `error: ${err}`; document.body.dataset.ready = "error"; });
})();
