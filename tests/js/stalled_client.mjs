// A viewer that subscribes to every channel and then never reads: the run must not slow down
// or stop for it (its frames are dropped and counted). node stalled_client.mjs ws://HOST:PORT
import WebSocket from "ws";

const ws = new WebSocket(process.argv[2], ["foxglove.websocket.v1"]);
let subscribed = 0;
ws.on("message", (data, binary) => {
  if (binary) return;
  const m = JSON.parse(data.toString());
  if (m.op === "advertise" && m.channels.length > 0) {
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: m.channels.map((c) => ({ id: c.id, channelId: c.id })) }));
    subscribed += m.channels.length;
    // Once it takes the camera and the numbers, nothing more is read: the server's writes back up.
    if (subscribed >= 5) ws._socket.pause();
  }
});
ws.on("error", () => {});
ws.on("close", () => process.exit(0));
setInterval(() => {}, 1000);
