// Outside judge: npm's @foxglove/ws-protocol client stays subscribed to every channel of a
// Foxglove WebSocket server until the server closes the connection. Prints "streaming" after
// the first message, then "closed CODE" and exits 0 when the server closes; exits 1 after 60 s.
// Usage: node foxglove_hold.mjs ws://127.0.0.1:PORT
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;  // a CommonJS package
const ws = new WebSocket(process.argv[2], [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
let messages = 0;
client.on("advertise", (channels) => { for (const c of channels) client.subscribe(c.id); });
client.on("message", () => { if (messages++ === 0) console.log("streaming"); });
ws.on("close", (code) => { console.log(`closed ${code} after ${messages} messages`); process.exit(0); });
setTimeout(() => { console.log("still open after 60 s"); process.exit(1); }, 60000);
