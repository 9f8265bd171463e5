// A viewer of mimic's live view through the Foxglove protocol client (@foxglove/ws-protocol):
// connects, subscribes to every channel, checks what it receives (JSON its channel's schema
// accepts, JPEG camera frames), disconnects and reconnects once, and exits 0 when both sessions
// received camera frames and reward terms. node live_client.mjs ws://127.0.0.1:PORT [--need TOPIC]...
import protocol from "@foxglove/ws-protocol";
import WebSocket from "ws";
import { check } from "./schema_check.mjs";

const { FoxgloveClient } = protocol;
const url = process.argv[2];
const need = [];
for (let i = 3; i < process.argv.length; ++i) if (process.argv[i] === "--need") need.push(process.argv[++i]);
const fail = (why) => {
  console.error(`live_client: ${why}`);
  process.exit(1);
};
setTimeout(() => fail(`timed out; still waiting for ${need.join(", ")}`), 120000).unref();

function session(label) {
  return new Promise((resolve) => {
    const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
    const channels = new Map(), subs = new Map(), got = {};
    let serverInfo = null;
    client.on("error", (e) => fail(`${label}: ${e.message ?? e}`));
    client.on("serverInfo", (info) => (serverInfo = info));
    client.on("status", (s) => s.level >= 2 && fail(`${label}: the server says ${s.message}`));
    client.on("advertise", (list) => {
      for (const c of list) {
        if (c.schemaEncoding !== "jsonschema" || c.encoding !== "json") fail(`${c.topic}: ${c.encoding}/${c.schemaEncoding}`);
        channels.set(c.id, { ...c, parsed: JSON.parse(c.schema) });
        subs.set(client.subscribe(c.id), c.id);
      }
    });
    client.on("message", ({ subscriptionId, data }) => {
      const c = channels.get(subs.get(subscriptionId));
      if (!c) fail(`${label}: a message for subscription ${subscriptionId}, which was never made`);
      const value = JSON.parse(new TextDecoder().decode(data));
      try {
        check(value, c.parsed, c.topic, c.schemaName.startsWith("mimic."));
      } catch (e) {
        fail(`${label}: ${e.message}`);
      }
      if (c.schemaName === "foxglove.CompressedImage") {
        const jpeg = Buffer.from(value.data, "base64");
        if (jpeg[0] !== 0xff || jpeg[1] !== 0xd8) fail(`${c.topic}: not a JPEG image`);
      }
      got[c.topic] = (got[c.topic] ?? 0) + 1;
      if (need.every((t) => (got[t] ?? 0) >= 3)) {
        if (!serverInfo) fail(`${label}: no serverInfo`);
        client.close();
        resolve(got);
      }
    });
  });
}

const first = await session("first");
const second = await session("reconnected");
console.log(JSON.stringify({ first, second }));
process.exit(0);
