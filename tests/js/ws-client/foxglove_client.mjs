// Connect to a Foxglove WebSocket server as @foxglove/ws-protocol's FoxgloveClient does (it offers
// only the subprotocol foxglove.websocket.v1), wait until TOPIC is advertised, subscribe to it,
// take one message, and print one JSON line: the subprotocol the server chose, its name, every
// advertised channel, the message's topic, log time (ns, as a string) and payload (base64), and
// every error the client reported. Exit 0 once the message came; 1 on a timeout or a closed
// connection, with the reason on stderr.
//
//   node foxglove_client.mjs ws://127.0.0.1:8765 cuppe/map/grid [TIMEOUT_S]

import wsProtocol from "@foxglove/ws-protocol"; // CommonJS: no named exports under ESM
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, topic, timeoutS = "30"] = process.argv.slice(2);
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const channels = new Map();
const errors = [];
let serverName = null;
let subscription = null;
let done = false;

function fail(why) {
  process.stderr.write(`${why}; advertised: ${[...channels.keys()].join(", ") || "nothing"}\n`);
  process.exit(1);
}

const timer = setTimeout(() => fail(`no message on ${topic} within ${timeoutS} s`), Number(timeoutS) * 1000);

client.on("error", (e) => errors.push(String(e?.message ?? e)));
client.on("serverInfo", (info) => {
  serverName = info.name;
});
client.on("advertise", (added) => {
  for (const ch of added) {
    channels.set(ch.topic, ch);
    if (ch.topic === topic && subscription === null) {
      subscription = client.subscribe(ch.id);
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  if (done || subscriptionId !== subscription) return;
  done = true;
  clearTimeout(timer);
  const bytes = Buffer.from(data.buffer, data.byteOffset, data.byteLength);
  const advertised = [...channels.values()]
    .map((ch) => ({ topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName }))
    .sort((a, b) => (a.topic < b.topic ? -1 : a.topic > b.topic ? 1 : 0));
  process.stdout.write(
    JSON.stringify({
      subprotocol: ws.protocol,
      server: serverName,
      channels: advertised,
      topic,
      logTime: String(timestamp),
      data: bytes.toString("base64"),
      errors,
    }) + "\n",
  );
  client.close();
});
client.on("close", (event) => {
  if (done) process.exit(0);
  fail(`the connection closed before a message came (code ${event?.code}${event?.reason ? `: ${event.reason}` : ""})`);
});
