// Outside judge: npm's @foxglove/ws-protocol client (the Foxglove team's) connects to a
// Foxglove WebSocket server, subscribes to the advertised channels whose topic starts with one
// of the given prefixes, and decodes each message with protobufjs from the schema the server
// advertised (a FileDescriptorSet). Prints one JSON object: serverInfo, the channels, and per
// topic the count and the first decoded message. Usage:
//   node foxglove_client.mjs ws://127.0.0.1:PORT COUNT PREFIX...
// Exits 0 once COUNT messages of every subscribed topic were decoded, 1 after 30 s without.
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;  // a CommonJS package

const [url, countText, ...prefixes] = process.argv.slice(2);
const wanted = Number(countText);
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const out = { serverInfo: null, channels: [], topics: {} };
const bySubscription = new Map();

client.on("serverInfo", (info) => { out.serverInfo = info; });
client.on("advertise", (channels) => {
  for (const c of channels) {
    out.channels.push({ id: c.id, topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding });
    if (!prefixes.some((p) => c.topic.startsWith(p))) continue;
    const set = descriptor.FileDescriptorSet.decode(Buffer.from(c.schema, "base64"));
    const type = protobuf.Root.fromDescriptor(set).lookupType(c.schemaName);
    bySubscription.set(client.subscribe(c.id), { topic: c.topic, type });
    out.topics[c.topic] = { count: 0, first: null };
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const s = bySubscription.get(subscriptionId);
  if (!s) return;
  const message = s.type.toObject(s.type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)),
                                  { longs: String, defaults: false });
  const t = out.topics[s.topic];
  if (t.count === 0) t.first = { receive_time_ns: timestamp.toString(), message };
  t.count += 1;
  const topics = Object.values(out.topics);
  if (topics.length > 0 && topics.every((x) => x.count >= wanted)) {
    console.log(JSON.stringify(out));
    client.close();
    process.exit(0);
  }
});
client.on("error", (e) => { console.error(`foxglove_client: ${e?.message ?? e}`); });
setTimeout(() => {
  console.log(JSON.stringify(out));
  console.error("foxglove_client: not every topic reached the count in 30 s");
  process.exit(1);
}, 30000);
