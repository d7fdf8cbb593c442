"""A mock vehicle's UDP socket: it talks to the configured GCS address until a GCS datagram arrives,
then answers whoever sent the last one (PX4 SITL's behaviour towards QGroundControl)."""

from __future__ import annotations

import logging
import socket

from sitl_mocks.spec import UdpLinkSpec

logger = logging.getLogger(__name__)
MAX_DATAGRAM = 65535


class UdpEndpoint:
    def __init__(self, link: UdpLinkSpec) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setblocking(False)
            self.sock.bind((link.bind_host, link.bind_port))
        except OSError:
            self.sock.close()
            raise
        self.remote: tuple[str, int] | None = (link.gcs_host, link.gcs_port) if link.gcs_port else None
        self.send_errors = 0

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def fileno(self) -> int:
        return self.sock.fileno()

    def read(self) -> list[bytes]:
        datagrams: list[bytes] = []
        while True:
            try:
                data, address = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return datagrams
            except ConnectionRefusedError:
                continue  # ICMP "port unreachable" for an earlier send: nobody listens yet
            datagrams.append(data)
            self.remote = (address[0], address[1])

    def write(self, data: bytes) -> None:
        if self.remote is None:
            return
        try:
            self.sock.sendto(data, self.remote)
        except OSError as err:  # GCS not up yet (ECONNREFUSED) or a full buffer: a lost datagram
            self.send_errors += 1
            if self.send_errors == 1:
                logger.debug("send to %s failed: %s", self.remote, err)

    def close(self) -> None:
        self.sock.close()
