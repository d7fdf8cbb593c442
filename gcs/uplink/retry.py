"""When the GCS side of a mission transfer re-sends: a retransmission timer fitted to the link.

The mission protocol is stop-and-wait, so every lost datagram costs one timeout. MAVSDK waits a fixed
0.5 s and gives up after 5 sends; ArduPilot re-requests only after 1 s. The machines here re-send after
a timeout estimated from the round trips they measure (Jacobson/Karels as in TCP, RFC 6298: smoothed
RTT plus four deviations, samples only from exchanges sent once), clamped to
[``item_timeout_min_s``, ``item_timeout_max_s``] and stretched by half after each timeout in a row (a
gentler back-off than TCP's doubling: radio loss is mostly not congestion, and at 30 % loss doubling
made the expected wait per item grow without bound; the bound still keeps a dead link from being
flooded), and give up only after ``link_silence_timeout_s`` without progress, so that seconds-long
fades are ridden out.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.uplink import UploadOptions

INITIAL_TIMEOUT_S = 0.25  # before the first round trip is measured (PX4's own re-request interval)
BACKOFF = 1.5  # the timeout grows by this factor after each timeout in a row ...
MAX_BACKOFF_STEPS = 12  # ... this many times at most (then item_timeout_max_s caps it anyway)


@dataclass(frozen=True, slots=True)
class ProtocolTiming:
    """The knobs of the GCS-side mission protocol (from ``[uplink]``; see ``UploadOptions``).

    item_timeout_min_s / item_timeout_max_s: bounds of the re-send timeout.
    link_silence_timeout_s: a transfer without progress for this long ends with TIMEOUT.
    download_window: item requests kept in flight on ArduPilot downloads (ArduPilot answers each
        request on its own; PX4 serves only the next seq or a repeat, so it always gets 1).
    final_ack_repeats: how many times the final MISSION_ACK of a download is sent (PX4 stays busy with
        the download until it hears one, and refuses the next upload meanwhile).
    """

    item_timeout_min_s: float = 0.05
    item_timeout_max_s: float = 1.0
    link_silence_timeout_s: float = 8.0
    download_window: int = 8
    final_ack_repeats: int = 2


class RetryTimer:
    """The re-send timeout of one vehicle's link; it keeps its RTT estimate from transfer to transfer."""

    def __init__(self, timing: ProtocolTiming) -> None:
        self.timing = timing
        self.srtt_s: float | None = None
        self.rttvar_s = 0.0
        self.samples = 0
        self._backoffs = 0

    def sample(self, rtt_s: float) -> None:
        """A round trip of an exchange sent only once (Karn's rule: never a re-sent one)."""
        rtt_s = max(0.0, rtt_s)
        if self.srtt_s is None:
            self.srtt_s, self.rttvar_s = rtt_s, rtt_s / 2
        else:
            self.rttvar_s = 0.75 * self.rttvar_s + 0.25 * abs(self.srtt_s - rtt_s)
            self.srtt_s = 0.875 * self.srtt_s + 0.125 * rtt_s
        self.samples += 1

    def expired(self) -> None:
        """A timeout fired: wait longer next time (bounded)."""
        self._backoffs = min(self._backoffs + 1, MAX_BACKOFF_STEPS)

    def progressed(self) -> None:
        self._backoffs = 0

    @property
    def timeout_s(self) -> float:
        t = self.timing
        base = INITIAL_TIMEOUT_S if self.srtt_s is None else self.srtt_s + 4 * self.rttvar_s
        base = min(max(base, t.item_timeout_min_s), t.item_timeout_max_s)
        return min(base * BACKOFF**self._backoffs, t.item_timeout_max_s)


def protocol_timing(options: UploadOptions) -> ProtocolTiming:
    """The direct client's timing from the ``[uplink]`` options."""
    return ProtocolTiming(
        item_timeout_min_s=options.item_timeout_min_s,
        item_timeout_max_s=options.item_timeout_max_s,
        link_silence_timeout_s=options.link_silence_timeout_s,
        download_window=options.download_window,
    )
