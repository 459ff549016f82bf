#!/usr/bin/env node
// A viewer of `hil run --live` made of Foxglove's own client (@foxglove/ws-protocol) on the `ws` socket:
// connects, subscribes to TOPIC... as soon as they are advertised, and prints one JSON line per event:
//   {"event":"serverInfo","name":...,"subprotocol":...}
//   {"event":"message","topic":...,"schemaName":...,"logTime":"<ns>","data":<the message, parsed>}
//   {"event":"done","reason":"all topics received"|"closed"|"timeout"}
// It stops once every topic has had --count messages (default 1), when the server closes, or after --timeout s.
//   node tools/ws-client/watch.cjs ws://127.0.0.1:8765 /scene/arena /tf [--count N] [--timeout S]
//                                  [--subprotocol foxglove.websocket.v1]
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  if (i < 0) return dflt;
  const v = args[i + 1];
  args.splice(i, 2);
  return v;
};
const count = Number(opt("--count", "1"));
const timeoutS = Number(opt("--timeout", "60"));
const subprotocol = opt("--subprotocol", FoxgloveClient.SUPPORTED_SUBPROTOCOL);
const [url, ...topics] = args;
if (!url || topics.length === 0) {
  process.stderr.write("usage: watch.cjs URL TOPIC... [--count N] [--timeout S] [--subprotocol P]\n");
  process.exit(2);
}

const out = (obj) => process.stdout.write(JSON.stringify(obj) + "\n");
const ws = new WebSocket(url, [subprotocol]);
const client = new FoxgloveClient({ ws });
const bySub = new Map();
const got = new Map(topics.map((t) => [t, 0]));
const decoder = new TextDecoder();
let finished = false;

function done(reason, code = 0) {
  if (finished) return;
  finished = true;
  out({ event: "done", reason });
  process.exitCode = code;
  client.close();
  // node exits once stdout is flushed and the socket closed (process.exit could cut a long line short);
  // the unref'd timer only ends a process something else still holds
  setTimeout(() => process.exit(code), 10000).unref();
}

const timer = setTimeout(() => done("timeout", 1), timeoutS * 1000);
client.on("serverInfo", (info) => out({ event: "serverInfo", name: info.name, subprotocol: ws.protocol }));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    if (got.has(ch.topic)) {
      bySub.set(client.subscribe(ch.id), ch);
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = bySub.get(subscriptionId);
  if (!ch || finished) return;
  const text = decoder.decode(data);
  out({ event: "message", topic: ch.topic, schemaName: ch.schemaName, encoding: ch.encoding,
        logTime: timestamp.toString(), data: ch.encoding === "json" ? JSON.parse(text) : text });
  got.set(ch.topic, got.get(ch.topic) + 1);
  if ([...got.values()].every((n) => n >= count)) {
    clearTimeout(timer);
    done("all topics received");
  }
});
client.on("error", (err) => process.stderr.write(`watch.cjs: ${err && err.message ? err.message : err}\n`));
client.on("close", () => {
  clearTimeout(timer);
  done("closed", [...got.values()].every((n) => n >= count) ? 0 : 1);
});
