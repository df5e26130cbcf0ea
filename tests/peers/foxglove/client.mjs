// The independent client of tests/integration/view_foxglove.rs: Foxglove's own WebSocket protocol client
// (@foxglove/ws-protocol) over `ws`, decoding every message with the schema the server
// advertised (protobuf FileDescriptorSets through protobufjs, JSON as JSON).
//
//   node client.mjs URL SECONDS [PAUSE_AT_S PAUSE_FOR_S]
//
// Subscribes to every advertised channel, listens for SECONDS after the first message and
// prints one JSON object on stdout: the advertised channels, and per topic the decoded
// messages with their arrival times (ms since the first message). With PAUSE_AT_S and
// PAUSE_FOR_S it stops reading the socket at PAUSE_AT_S for PAUSE_FOR_S (a stalled viewer:
// the server's per-client queue fills up while the kernel's buffers do).
// Exits 1 with a message on stderr on any protocol or decoding error.

import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import "protobufjs/ext/descriptor.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const [url, secondsArg, pauseAtArg, pauseForArg] = process.argv.slice(2);
const seconds = Number(secondsArg);
if (!url || !(seconds > 0)) {
  console.error("usage: node client.mjs URL SECONDS [PAUSE_AT_S PAUSE_FOR_S]");
  process.exit(2);
}
const pauseAt = pauseAtArg === undefined ? null : Number(pauseAtArg);
const pauseFor = pauseForArg === undefined ? 0 : Number(pauseForArg);

function fail(why) {
  console.error(`foxglove client: ${why}`);
  process.exit(1);
}

// The Rust SDK (0.30) names the protocol's version 1 `foxglove.sdk.v1` (inline schemas in
// `advertise`, the messages of the ws-protocol spec this package implements) and refuses
// other names; `foxglove.sdk.v1.1` (a schema table) is not offered, as this client does not
// speak it. The package's own name for v1 is offered too, for servers that use it.
const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const channels = new Map(); // channel id -> { topic, decode }
const subscriptions = new Map(); // subscription id -> channel id
const advertised = [];
const received = {}; // topic -> [{ t, msg }]
let first = null;
let serverName = null;

function decoderFor(ch) {
  if (ch.encoding === "json") {
    const text = new TextDecoder();
    return (bytes) => JSON.parse(text.decode(bytes));
  }
  if (ch.encoding === "protobuf") {
    if (ch.schemaEncoding !== undefined && ch.schemaEncoding !== "protobuf") {
      fail(`${ch.topic}: protobuf messages with a ${ch.schemaEncoding} schema`);
    }
    const root = protobuf.Root.fromDescriptor(Buffer.from(ch.schema, "base64"));
    const type = root.lookupType(ch.schemaName);
    return (bytes) =>
      type.toObject(type.decode(bytes), { longs: Number, enums: String, defaults: true });
  }
  fail(`${ch.topic}: unexpected message encoding ${ch.encoding}`);
}

client.on("serverInfo", (info) => {
  serverName = info.name;
});
client.on("error", (e) => fail(`connection error: ${e && e.message}`));
client.on("close", () => {
  if (first === null || Date.now() - first < seconds * 1000) {
    fail("the server closed the connection early");
  }
});
client.on("advertise", (list) => {
  for (const ch of list) {
    advertised.push({
      id: ch.id,
      topic: ch.topic,
      encoding: ch.encoding,
      schemaName: ch.schemaName,
      schemaEncoding: ch.schemaEncoding ?? null,
    });
    let decode;
    try {
      decode = decoderFor(ch);
    } catch (e) {
      fail(`${ch.topic}: cannot load the advertised schema ${ch.schemaName}: ${e.message}`);
    }
    channels.set(ch.id, { topic: ch.topic, decode });
    received[ch.topic] = [];
    subscriptions.set(client.subscribe(ch.id), ch.id);
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const id = subscriptions.get(subscriptionId);
  const ch = channels.get(id);
  if (!ch) {
    fail(`a message for unknown subscription ${subscriptionId}`);
  }
  const now = Date.now();
  if (first === null) {
    first = now;
    setTimeout(finish, seconds * 1000);
    if (pauseAt !== null) {
      setTimeout(() => {
        ws._socket.pause();
        setTimeout(() => ws._socket.resume(), pauseFor * 1000);
      }, pauseAt * 1000);
    }
  }
  let msg;
  try {
    msg = ch.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (e) {
    fail(`${ch.topic}: cannot decode a message: ${e.message}`);
  }
  received[ch.topic].push({ t: now - first, msg });
});

function finish() {
  process.stdout.write(JSON.stringify({ server: serverName, subprotocol: ws.protocol, advertised, received }) + "\n", () => {
    client.close();
    process.exit(0);
  });
}

// Bounded whatever happens: a server that never sends fails the run, not hangs it.
setTimeout(() => {
  if (first === null) fail("no message arrived within 60 s");
}, 60_000);
