// A Foxglove WebSocket client of pFoxglove, with Foxglove's own client library
// (@foxglove/ws-protocol) over npm `ws`, offering the Foxglove SDK's subprotocol.
//
//   node live_client.mjs ws://127.0.0.1:PORT SECONDS
//
// It records the advertised channels, subscribes to /NAV_X, /scene and /nav/pose, checks each
// /scene and /nav/pose message against Foxglove's JSON schemas (@foxglove/schemas, ajv), posts
// DEPLOY=false (allowed) and DESIRED_SPEED=5 (refused), and after SECONDS prints one JSON
// object: channels, the NAV_X records received, the schema checks and the server's statuses.
// Prints "subscribed" on stderr once its subscriptions are made.
import { createRequire } from "node:module";
const require = createRequire(import.meta.url);
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const Ajv = require("ajv");
const foxglove = require("@foxglove/schemas/jsonschema");

const [url, seconds = "6"] = process.argv.slice(2);
const ajv = new Ajv({ strict: false, allErrors: true });
const validate = {
  "/scene": ajv.compile(foxglove.SceneUpdate),
  "/nav/pose": ajv.compile(foxglove.PoseInFrame),
};
const out = {
  subprotocol: null, server_name: null, channels: [], nav_x: [], checked: {}, schema_errors: [],
  statuses: [], scene_entities: [], deploy_posted: false,
};
const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
ws.on("open", () => { out.subprotocol = ws.protocol; });
const client = new FoxgloveClient({ ws });
const topics = new Map(); // subscription id -> topic
const subOf = new Map(); // channel id -> subscription id
const gone = new Set(); // channel ids unadvertised
let posted = false;
const wanted = ["/NAV_X", "/scene", "/nav/pose"];
let clientChannels = {};
const dec = new TextDecoder();

client.on("serverInfo", (info) => {
  out.server_name = info.name;
  out.capabilities = info.capabilities;
});
client.on("status", (s) => {
  out.statuses.push({ level: s.level, message: s.message });
  // The SDK (foxglove 0.30) sends an advertisement before it records the channel for the
  // client, so a subscription sent at once can be refused as unknown; ask again, as a viewer
  // that retries would.
  const m = /^Unknown channel ID: (\d+)$/.exec(s.message);
  const id = m && Number(m[1]);
  if (m && subOf.has(id)) {
    const topic = topics.get(subOf.get(id));
    topics.delete(subOf.get(id));
    subOf.delete(id);
    setTimeout(() => {
      if (!gone.has(id) && ![...topics.values()].includes(topic)) {
        const sub = client.subscribe(id);
        topics.set(sub, topic);
        subOf.set(id, sub);
      }
    }, 50);
  }
});
client.on("advertise", (channels) => {
  for (const c of channels) {
    out.channels.push({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName,
                        schemaEncoding: c.schemaEncoding, schema_parses: parses(c.schema) });
    if (wanted.includes(c.topic) && ![...topics.values()].includes(c.topic)) {
      const sub = client.subscribe(c.id);
      topics.set(sub, c.topic);
      subOf.set(c.id, sub);
      if (topics.size === wanted.length && !posted) {
        posted = true;
        console.error("subscribed");
        post();
      }
    }
  }
});
// A closed channel's topic is subscribed again when it is advertised again, as a viewer does.
client.on("unadvertise", (ids) => {
  for (const id of ids) {
    gone.add(id);
    if (subOf.has(id)) {
      topics.delete(subOf.get(id));
      subOf.delete(id);
    }
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const topic = topics.get(subscriptionId);
  const body = JSON.parse(dec.decode(data));
  if (topic === "/NAV_X") {
    out.nav_x.push([body.value, body.time]);
  } else if (validate[topic]) {
    out.checked[topic] = (out.checked[topic] ?? 0) + 1;
    if (!validate[topic](body) && out.schema_errors.length < 10) {
      out.schema_errors.push(`${topic}: ${ajv.errorsText(validate[topic].errors)}`);
    }
    if (topic === "/scene") {
      for (const e of body.entities) if (!out.scene_entities.includes(e.id)) out.scene_entities.push(e.id);
    }
  }
});
client.on("error", (e) => out.statuses.push({ level: -1, message: String(e) }));

function parses(s) {
  try { JSON.parse(s); return true; } catch { return false; }
}

function post() {
  const deploy = client.advertise({ topic: "/DEPLOY", encoding: "json", schemaName: "moos.String" });
  const speed = client.advertise({ topic: "/DESIRED_SPEED", encoding: "json", schemaName: "moos.Double" });
  clientChannels = { deploy, speed };
  // after a little live NAV_X: stop the vehicle, then try a variable off the allow-list
  setTimeout(() => {
    client.sendMessage(deploy, new TextEncoder().encode(JSON.stringify({ value: "false" })));
    out.deploy_posted = true;
    client.sendMessage(speed, new TextEncoder().encode("5"));
  }, 1500);
}

setTimeout(() => {
  console.log(JSON.stringify(out));
  client.close();
  process.exit(0);
}, Number(seconds) * 1000);
