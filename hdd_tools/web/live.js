// The live view's plot page: speaks the Foxglove WebSocket protocol to the same process (ws_port from
// /config.json), subscribes to the JSON channel /live_view/loop_plot (batches of decimated samples of
// /hdd/controller_state) and plots r and y, e and u against simulated time with uPlot.
// window.liveView.points counts the points received (the headless-browser test waits on it).
"use strict";

const PLOT_TOPIC = "/live_view/loop_plot";
const WINDOW_POINTS = 4000; // points kept per curve (the rest scrolls out)
const UM = 1e6; // m -> um

window.liveView = { points: 0, connected: false, lastSample: -1 };

const data = { t: [], r: [], y: [], e: [], u: [] };

function makeChart(el, title, series, unit) {
  const opts = {
    title: title,
    width: Math.max(window.innerWidth - 40, 400),
    height: 150,
    scales: { x: { time: false } },
    axes: [{ label: "simulated time [s]" }, { label: unit }],
    series: [{ label: "t [s]" }].concat(series),
  };
  return new uPlot(opts, [[]].concat(series.map(() => [])), el);
}

const charts = {
  pos: makeChart(document.getElementById("pos"), "reference r and measurement y",
    [{ label: "r [um]", stroke: "#1f77b4", width: 2 }, { label: "y [um]", stroke: "#d62728", width: 1.5 }], "um"),
  err: makeChart(document.getElementById("err"), "tracking error e = r - y",
    [{ label: "e [um]", stroke: "#2ca02c", width: 1.5 }], "um"),
  cmd: makeChart(document.getElementById("cmd"), "command u (saturated)",
    [{ label: "u [V]", stroke: "#9467bd", width: 1.5 }], "V"),
};

function setStatus(text) {
  document.getElementById("status").textContent = text;
}

function appendBatch(batch) {
  for (let i = 0; i < batch.t.length; i++) {
    data.t.push(batch.t[i]);
    data.r.push(batch.r[i] === null ? null : batch.r[i] * UM);
    data.y.push(batch.y[i] === null ? null : batch.y[i] * UM);
    data.e.push(batch.e[i] === null ? null : batch.e[i] * UM);
    data.u.push(batch.u[i]);
  }
  const extra = data.t.length - WINDOW_POINTS;
  if (extra > 0) {
    for (const key of Object.keys(data)) data[key].splice(0, extra);
  }
  window.liveView.points += batch.t.length;
  window.liveView.lastSample = batch.sample[batch.sample.length - 1];
}

let redrawPending = false;
function redraw() {
  redrawPending = false;
  charts.pos.setData([data.t, data.r, data.y]);
  charts.err.setData([data.t, data.e]);
  charts.cmd.setData([data.t, data.u]);
  setStatus(`receiving: ${window.liveView.points} points, last sample ${window.liveView.lastSample}`);
}

function connect(wsPort) {
  const url = `ws://${window.location.hostname}:${wsPort}`;
  const ws = new WebSocket(url, ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  const subscriptionId = 1;
  const decoder = new TextDecoder();
  ws.onopen = () => {
    window.liveView.connected = true;
    setStatus(`connected to ${url}, waiting for ${PLOT_TOPIC}`);
  };
  ws.onmessage = (event) => {
    if (typeof event.data === "string") {
      const msg = JSON.parse(event.data);
      if (msg.op === "advertise") {
        const channel = msg.channels.find((c) => c.topic === PLOT_TOPIC);
        if (channel) {
          ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: subscriptionId, channelId: channel.id }] }));
        }
      }
      return;
    }
    const view = new DataView(event.data);
    // Binary opcode 0x01 "message data": u8 opcode, u32 subscription id, u64 log time, payload.
    if (view.getUint8(0) !== 1 || view.getUint32(1, true) !== subscriptionId) return;
    appendBatch(JSON.parse(decoder.decode(new Uint8Array(event.data, 13))));
    if (!redrawPending) {
      redrawPending = true;
      window.requestAnimationFrame(redraw);
    }
  };
  ws.onclose = () => {
    window.liveView.connected = false;
    setStatus("disconnected; reconnecting in 1 s");
    window.setTimeout(() => connect(wsPort), 1000);
  };
}

fetch("/config.json")
  .then((response) => response.json())
  .then((config) => connect(config.ws_port))
  .catch((error) => console.error(`live view: cannot read /config.json: ${error}`));
