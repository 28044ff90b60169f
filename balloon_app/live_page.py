"""The balloon's live page (``cosim run ... --live``, on by default with ``--hil``), served by orchestrator.live.

It polls /state five times a second and shows the run's clock and status, the payload against its reference
in plan and in height, the swing rates, the tensions, each robot's measured speed and commanded wheel speeds,
each HIL robot's link (round trip, dropped frames), the pacer's lateness, and a Stop button (Ctrl-C's effect:
the robots are commanded to stop, the results kept, exit 130).
"""

from __future__ import annotations

from orchestrator.live import LIVE_FETCH_SCRIPT, LivePage

from cosim.parameters import ROBOT_COUNTS
from cosim.robot_layout import robot_name

ROBOT_FIELDS = ("vx", "vy", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr", "link.round_trip", "link.frames_dropped")


def live_endpoints() -> tuple[str, ...]:
    """The values the page shows, for up to the most robots a build makes (those a run lacks are left out)."""
    names = [f"plant.payload.{a}" for a in ("x", "y", "z", "dphi", "dtheta")] + [f"mpc.ref.{a}" for a in "xyz"]
    robots = range(1, max(ROBOT_COUNTS) + 1)
    names += [f"plant.tether{i}.tension" for i in robots] + ["plant.payload.tension"]
    names += [f"{robot_name(i)}.{f}" for i in robots for f in ROBOT_FIELDS]
    return tuple(names)


PAGE = """<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>cosim live</title>
<style>
body{font-family:sans-serif;margin:1em;color:#222} h1{font-size:1.3em} .row{display:flex;gap:1.5em;flex-wrap:wrap}
svg{border:1px solid #ccc;background:#fafafa} td,th{padding:.15em .6em;text-align:right} th{text-align:left}
button{font-size:1.2em;padding:.3em 1.2em;background:#c0392b;color:#fff;border:0;border-radius:4px}
.ok{color:#1e8449}.bad{color:#c0392b}
</style></head><body>
<h1>t = <span id="clock">-</span> s &nbsp; <span id="status">starting</span>
&nbsp; <button id="stop">Stop</button></h1>
<div class="row">
 <div><b>Payload in plan</b> (x right, y up; reference: green)<br><svg id="plan" width="300" height="300"></svg></div>
 <div><b>Height z [m]</b> (last 30 s)<br><svg id="height" width="420" height="140"></svg><br>
  <b>Swing rates [rad/s]</b><br><svg id="swing" width="420" height="140"></svg></div>
</div>
<table><tr><th>payload [m]</th><td id="payload.x">-</td><td id="payload.y">-</td><td id="payload.z">-</td>
<th>reference [m]</th><td id="ref.x">-</td><td id="ref.y">-</td><td id="ref.z">-</td><th>error [cm]</th><td id="error">-</td></tr>
<tr><th>swing rate x, y [rad/s]</th><td id="payload.dphi">-</td><td id="payload.dtheta">-</td></tr>
<tr><th>tensions [N]</th><td id="tensions" colspan="6">-</td></tr>
<tr><th>lateness [ms]</th><td id="lateness" colspan="6">- (not paced)</td></tr></table>
<table id="robots"><tr><th>robot</th><th>measured speed [m/s]</th><th>commanded wheel speeds FL FR RL RR [rad/s]</th>
<th>link</th></tr></table>
""" + LIVE_FETCH_SCRIPT + """<script>
const history = [];
const v = (s, name) => (s.values || {})[name];
const fmt = (x, d) => (x === undefined || x === null) ? '-' : Number(x).toFixed(d);
function line(points, xs, ys, colour) {
  return '<polyline fill="none" stroke="' + colour + '" stroke-width="1.5" points="' +
    points.map(p => xs(p[0]).toFixed(1) + ',' + ys(p[1]).toFixed(1)).join(' ') + '"/>';
}
function chart(id, series, colours) {
  const svg = document.getElementById(id), w = svg.width.baseVal.value, h = svg.height.baseVal.value;
  const all = series.flat(); if (!all.length) return;
  const t0 = Math.min(...all.map(p => p[0])), t1 = Math.max(...all.map(p => p[0]), t0 + 1);
  let lo = Math.min(...all.map(p => p[1])), hi = Math.max(...all.map(p => p[1]));
  if (hi - lo < 1e-3) { lo -= 5e-4; hi += 5e-4; }
  const xs = t => 5 + (w - 10) * (t - t0) / (t1 - t0), ys = y => h - 5 - (h - 10) * (y - lo) / (hi - lo);
  svg.innerHTML = series.map((s, k) => line(s, xs, ys, colours[k])).join('') +
    '<text x="5" y="12" font-size="10">' + hi.toPrecision(3) + '</text><text x="5" y="' + (h - 7) +
    '" font-size="10">' + lo.toPrecision(3) + '</text>';
}
function plan() {
  const pts = history.map(s => [v(s, 'plant.payload.x'), v(s, 'plant.payload.y')]).filter(p => p[0] !== undefined);
  const ref = history.map(s => [v(s, 'mpc.ref.x'), v(s, 'mpc.ref.y')]).filter(p => p[0] !== undefined);
  const all = pts.concat(ref); if (!all.length) return;
  const svg = document.getElementById('plan'), n = 300;
  const cx = (Math.min(...all.map(p => p[0])) + Math.max(...all.map(p => p[0]))) / 2;
  const cy = (Math.min(...all.map(p => p[1])) + Math.max(...all.map(p => p[1]))) / 2;
  const half = Math.max(0.25, ...all.map(p => Math.max(Math.abs(p[0] - cx), Math.abs(p[1] - cy)))) * 1.15;
  const xs = x => n / 2 + (n / 2) * (x - cx) / half, ys = y => n / 2 - (n / 2) * (y - cy) / half;
  svg.innerHTML = line(ref, xs, ys, 'green') + line(pts, xs, ys, '#1f77b4') +
    (pts.length ? '<circle r="4" fill="black" cx="' + xs(pts.at(-1)[0]) + '" cy="' + ys(pts.at(-1)[1]) + '"/>' : '');
}
async function refresh() {
  let s;
  try { s = await (await liveFetch('/state')).json(); } catch (e) {
    document.getElementById('status').textContent = 'the run has ended (no server)'; return; }
  document.getElementById('clock').textContent = fmt(s.time, 2);
  document.getElementById('status').textContent = s.stop_requested && s.status === 'running' ? 'stopping' : s.status;
  if (s.status === 'running' && (!history.length || history.at(-1).time !== s.time)) history.push(s);
  while (history.length && s.time - history[0].time > 30) history.shift();
  for (const a of ['x', 'y', 'z', 'dphi', 'dtheta']) {
    const cell = document.getElementById('payload.' + a); if (cell) cell.textContent = fmt(v(s, 'plant.payload.' + a), 4); }
  for (const a of ['x', 'y', 'z']) document.getElementById('ref.' + a).textContent = fmt(v(s, 'mpc.ref.' + a), 3);
  if (v(s, 'mpc.ref.x') !== undefined) document.getElementById('error').textContent = fmt(100 * Math.hypot(
    ...['x', 'y', 'z'].map(a => v(s, 'plant.payload.' + a) - v(s, 'mpc.ref.' + a))), 2);
  document.getElementById('tensions').textContent = Object.keys(s.values || {}).filter(k => k.endsWith('.tension'))
    .map(k => k.split('.')[1] + ' ' + fmt(s.values[k], 2)).join(', ');
  if (s.lateness) document.getElementById('lateness').textContent = 'last ' + fmt(1e3 * s.lateness.last_s, 2) +
    ', max ' + fmt(1e3 * s.lateness.max_s, 2) + ', missed deadlines ' + s.lateness.missed + ' of ' + s.lateness.steps;
  const robots = [...new Set(Object.keys(s.values || {}).filter(k => /^ugv\\d+\\./.test(k)).map(k => k.split('.')[0]))];
  document.getElementById('robots').innerHTML = document.getElementById('robots').rows[0].outerHTML + robots.map(r => {
    const rtt = v(s, r + '.link.round_trip'), dropped = v(s, r + '.link.frames_dropped');
    const link = rtt === undefined ? 'simulated' : '<span class="' + (s.status === 'running' ? 'ok' : 'bad') + '">' +
      fmt(1e3 * rtt, 2) + ' ms round trip, ' + dropped + ' dropped</span>';
    return '<tr><th>' + r + '</th><td id="' + r + '.speed">' + fmt(Math.hypot(v(s, r + '.vx'), v(s, r + '.vy')), 4) +
      '</td><td>' + ['fl', 'fr', 'rl', 'rr'].map(w => fmt(v(s, r + '.wheel_' + w), 2)).join(' ') + '</td><td>' + link + '</td></tr>';
  }).join('');
  chart('height', [history.map(h => [h.time, v(h, 'plant.payload.z')]), history.map(h => [h.time, v(h, 'mpc.ref.z')])
    .filter(p => p[1] !== undefined)], ['#1f77b4', 'green']);
  chart('swing', [history.map(h => [h.time, v(h, 'plant.payload.dphi')]), history.map(h => [h.time, v(h, 'plant.payload.dtheta')])],
    ['#1f77b4', '#ff7f0e']);
  plan();
}
document.getElementById('stop').onclick = async () => {
  document.getElementById('stop').disabled = true; await liveFetch('/stop', {method: 'POST'}); };
setInterval(refresh, 200); refresh();
</script></body></html>
"""


def live_page() -> LivePage:
    """The page and the values it needs."""
    return LivePage(PAGE, live_endpoints())
