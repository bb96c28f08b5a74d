"""Live view: a run's samples served to the Foxglove app over a local websocket (foxglove-sdk).

``flexcosim run --live`` starts a :class:`LiveServer` on 127.0.0.1 (open
``ws://127.0.0.1:<port>`` in Foxglove: "Open connection" → Foxglove WebSocket). For each run it
serves, :meth:`LiveServer.sink` gives the run a :class:`LiveSink`: the same topics, protobuf
schemas, channel metadata and message bytes as the MCAP file, from the same encoder
(cosim.recording.encoder; one message per unit per sample, log_time = k·step ns), the
``/scene`` topic included (cosim.recording.scene): what the recording holds is what the live
view shows. Pair it with ``--realtime`` to watch at
wall-clock speed; without pacing the run goes as fast as it can and the server drops what a
slow client cannot take.
"""

from __future__ import annotations

import numpy as np

from cosim.recording.channels import ChannelSpec
from cosim.recording.encoder import Encoding

DEFAULT_PORT = 8765


class LiveSink:
    """Sends each step's messages (units whose period divides k) to the server's clients."""

    def __init__(self, encoding: Encoding, context):
        import foxglove
        self.steps = 0
        self._step_ns = encoding.step_ns
        self._topics = []
        for topic in encoding.topics:
            schema = foxglove.Schema(name=topic.schema.name, encoding=topic.schema.encoding,
                                     data=topic.schema.data)
            channel = foxglove.Channel(topic.channel.topic, message_encoding="protobuf",
                                       schema=schema, metadata=topic.channel.metadata,
                                       context=context)
            self._topics.append((topic.plan, channel))
        self._scene = encoding.scene
        if self._scene is not None:
            record = self._scene.schema
            self._scene_channel = foxglove.Channel(
                self._scene.channel.topic, message_encoding="protobuf",
                schema=foxglove.Schema(name=record.name, encoding=record.encoding,
                                       data=record.data),
                metadata=self._scene.channel.metadata, context=context)

    def append(self, bus: np.ndarray) -> None:
        k = self.steps
        log_time = k * self._step_ns
        for plan, channel in self._topics:
            if k % plan.period == 0:
                channel.log(plan.message(bus), log_time=log_time)
        if self._scene is not None and k % self._scene.period == 0:
            self._scene_channel.log(self._scene.message(bus, k), log_time=log_time)
        self.steps = k + 1

    def close(self, status: str, reason: str, metadata: dict[str, str]) -> None:
        """Withdraws the run's channels from the server."""
        for _, channel in self._topics:
            channel.close()
        self._topics = []
        if self._scene is not None:
            self._scene_channel.close()
            self._scene = None


class LiveServer:
    """A Foxglove websocket server on ``host``:``port`` (port 0: any free port; the bound
    one is ``self.port``). :meth:`sink` serves one run; :meth:`close` stops the server."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 name: str = "flexcosim"):
        import foxglove
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name=name, host=host, port=port,
                                            context=self.context)
        self.host, self.port = host, self.server.port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def sink(self, channels: list[ChannelSpec], step: float, scene=None) -> LiveSink:
        """The sink of a run recording ``channels`` at communication ``step`` [s], drawing
        ``scene`` (cosim.recording.scene.SceneSpec or None) on ``/scene``."""
        return LiveSink(Encoding(channels, step, scene), self.context)

    def close(self) -> None:
        """Stops the server (idempotent)."""
        if self.server is not None:
            self.server.stop()
            self.server = None
