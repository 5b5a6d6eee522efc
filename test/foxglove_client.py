"""
A client of the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``) for the tests.

What the Foxglove app does, no more: read ``serverInfo`` and ``advertise`` (channels, their
schemas), send ``subscribe``, and read binary ``messageData`` frames (opcode 1, uint32
subscription id, uint64 log time, payload).  JSON payloads are decoded with ``json``, the
protobuf scene with the FileDescriptorSet the server advertised (google.protobuf).
"""
import base64
import json
import struct
import time

from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'


class FoxgloveClient:
    """One connection; ``channels`` {topic: advertised channel}, ``latest`` {topic: payload}."""

    def __init__(self, port: int, host: str = '127.0.0.1', spin=None):
        self.ws = connect(f'ws://{host}:{port}', subprotocols=[SUBPROTOCOL], open_timeout=10,
                          max_size=2 ** 26)
        self.channels, self.by_sub, self.received = {}, {}, []
        self._next = 1
        #: called between reads: the test's own ROS graph keeps spinning while it waits
        self._spin = spin or (lambda: None)

    def close(self):
        self.ws.close()

    def pump(self, timeout: float = 0.2):
        """Read what arrives within ``timeout`` s (advertisements and messages)."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            if isinstance(frame, str):
                d = json.loads(frame)
                if d.get('op') == 'advertise':
                    for c in d['channels']:
                        self.channels[c['topic']] = c
                elif d.get('op') == 'unadvertise':
                    gone = set(d['channelIds'])
                    self.channels = {t: c for t, c in self.channels.items()
                                     if c['id'] not in gone}
            elif frame[:1] == b'\x01':
                sub, log_time = struct.unpack('<IQ', frame[1:13])
                topic = self.by_sub.get(sub)
                self.received.append((time.monotonic(), topic, log_time, frame[13:]))

    def wait_for(self, predicate, timeout: float = 30.0, what=None):
        """Pump until ``predicate()`` is true; give it (or raise AssertionError)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            got = predicate()
            if got:
                return got
            self._spin()
            self.pump(0.05)
        raise AssertionError(f'not within {timeout:g} s: {predicate}'
                             + (f'; {what()}' if what else ''))

    def subscribe(self, *topics):
        subs = []
        for t in topics:
            sid, self._next = self._next, self._next + 1
            self.by_sub[sid] = t
            subs.append({'id': sid, 'channelId': self.channels[t]['id']})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def messages(self, topic: str) -> list:
        """Give the decoded payloads received on ``topic``, oldest first."""
        return [self.decode(topic, p) for _, t, _, p in self.received if t == topic]

    def decode(self, topic: str, payload: bytes):
        c = self.channels[topic]
        if c['encoding'] == 'json':
            return json.loads(payload)
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(c['schema']))
        pool = descriptor_pool.DescriptorPool()
        for f in fds.file:
            pool.Add(f)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(c['schemaName']))
        return cls.FromString(payload)
