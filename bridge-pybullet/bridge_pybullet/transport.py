"""iceoryx2 plumbing, as `shared/runtime/src/transport.rs` has it: the per-user `inhand_<uid>_` domain, one node per
process named `<component>/<run id>`, publish-subscribe services `inhand/<run>/<topic>` with
the same attributes, and one wake-up event per consumer `inhand/<run>/wake/<component>`."""

import ctypes
import json
import os
import pathlib
import re
import time

import iceoryx2 as iox2

# Every name and number of the protocol comes from the Rust side's contract (`inhand contract
# --json`, kept beside this file as contract.json: a Rust test fails when it is stale, and
# tests/test_contract.py checks it against the binary in use).
CONTRACT = json.loads((pathlib.Path(__file__).with_name("contract.json")).read_text())

# The domain of a user's runs, per user as the Rust processes have it ({uid}: the effective uid).
PREFIX_PATTERN = CONTRACT["domain_prefix"]
ROOT_PATH_PATTERN = CONTRACT["root_path"]
# Lockstep: the recorder is woken every RECORDER_BATCH cycles; the simulator runs at most
# RECORDER_LAG cycles ahead of its acknowledgement.
RECORDER_BATCH = CONTRACT["recorder_batch"]
RECORDER_LAG = CONTRACT["recorder_lag"]
SUBSCRIBER_BUFFER = CONTRACT["service"]["subscriber_buffer"]
MAX_PUBLISHERS = CONTRACT["service"]["max_publishers"]
MAX_SUBSCRIBERS = CONTRACT["service"]["max_subscribers"]
HISTORY_SIZE = CONTRACT["service"]["history_size"]
DEAD_PEER_CHECK_S = CONTRACT["dead_peer_check_ms"] / 1000
# The largest event id of a wake-up event (every notification carries 0): a wait walks one
# counter per id.
EVENT_ID_MAX_VALUE = CONTRACT["event_id_max_value"]
COMPONENTS = tuple(c["name"] for c in CONTRACT["components"])
# The bridge's engines (the simulator processes this package provides).
BRIDGE_ENGINES = ("pybullet", "mujoco-py")
# Each component's process, as an error names it: the bridge for the simulator.
BINARIES = {
    c["name"]: " or ".join(dict.fromkeys(c["process"][e] for e in BRIDGE_ENGINES)) for c in CONTRACT["components"]
}



def process_names(sim):
    """Each component's process in a run on engine `sim`, as the Rust components name them."""
    return {c["name"]: c["process"][sim] for c in CONTRACT["components"]}


# The run's graph: topic → stream (frame, producer, consumers and when each is woken).
STREAMS = {s["topic"]: s for s in CONTRACT["streams"]}


def _topic(producer, frame):
    (topic,) = [t for t, s in STREAMS.items() if s["producer"] == producer and s["frame"] == frame]
    return topic


SIM_STATE = _topic("simulator", "SimState")
GROUND_TRUTH = _topic("simulator", "GroundTruth")
SENSED_STATE = _topic("noise", "SimState")
COMMAND = _topic("controller", "JointCommand")
RECORDER_ACK = _topic("recorder", "FrameHeader")
SIMULATOR_REJECTIONS = next(c["rejections_topic"] for c in CONTRACT["components"] if c["name"] == "simulator")
CONTROLLER_REJECTIONS = next(c["rejections_topic"] for c in CONTRACT["components"] if c["name"] == "controller")
# The components by role (the contract's names, checked by tests/test_contract.py).
SIMULATOR, NOISE, CONTROLLER, RECORDER = "simulator", "noise", "controller", "recorder"
TOPICS = (SIM_STATE, GROUND_TRUTH, SENSED_STATE, COMMAND, RECORDER_ACK, SIMULATOR_REJECTIONS, CONTROLLER_REJECTIONS)


def consumers(topic):
    """Every consumer of `topic`: the notifiers its outbox holds."""
    return [c["component"] for c in STREAMS[topic]["consumers"]]


def woken_by(topic, last=False):
    """The consumers a frame of `topic` wakes (the episode's last frame may wake more)."""
    wanted = ("every", "last") if last else ("every",)
    return tuple(c["component"] for c in STREAMS[topic]["consumers"] if c["woken"] in wanted)


def awaited_by_the_simulator():
    """(component, topic, frame name) for each peer the simulator waits for: the first stream
    it publishes (its publisher exists once its subscribers do)."""
    awaited = []
    for name in COMPONENTS:
        if name == "simulator":
            continue
        mine = [t for t, s in STREAMS.items() if s["producer"] == name and s["role"] != "rejections"]
        if mine:
            awaited.append((name, mine[0], STREAMS[mine[0]]["frame"]))
    return awaited


# The environment variable in which the launcher names the core of a component's loop.
CORE_ENV = CONTRACT["core_env"]


def settle():
    """Moves this process to the core the launcher named, once its ports are up (start-up runs
    on every core, the serial loop on one), as `inhand_runtime::placement::settle`."""
    core = os.environ.get(CORE_ENV)
    if core is None:
        return
    try:
        os.sched_setaffinity(0, {int(core)})
    except (ValueError, OSError):
        pass


def service_name(run_id, topic):
    return CONTRACT["service_name"].format(run_id=run_id, topic=topic)


def node_name(component, run_id):
    return CONTRACT["node_name"].format(component=component, run_id=run_id)


def wake_topic(component):
    return CONTRACT["wake_topic"].format(component=component)


class TransportError(Exception):
    pass


class PeerDied(TransportError):
    def __init__(self, components, names=None):
        names = names or BINARIES
        super().__init__(f"{', '.join(names[c] for c in components)} died (its iceoryx2 node is dead)")
        self.components = components


class LayoutMismatch(TransportError):
    pass


class PeerSilent(TransportError):
    """A peer alive but silent past the timeout."""


class PeersNotUp(TransportError):
    """Peers that never came up within the start-up timeout."""


def run_tag(run_id):
    """FNV-1a of the run id, as `transport::run_tag`."""
    h = 0xCBF29CE484222325
    for b in run_id.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def validate_run_id(run_id):
    if not (1 <= len(run_id) <= 40 and re.fullmatch(r"[A-Za-z0-9_-]+", run_id)):
        raise TransportError(f"run id {run_id!r} must be 1–40 characters of A–Z, a–z, 0–9, '-' or '_'")


def inhand_config():
    iox2.set_log_level(iox2.LogLevel.Error)
    config = iox2.config.default()
    g = config.global_cfg
    g.prefix = iox2.FileName.new(PREFIX_PATTERN.format(uid=os.geteuid()))
    g.root_path = iox2.Path.new(ROOT_PATH_PATTERN.format(uid=os.geteuid()))
    # A dead peer's node is the evidence that tells a killed component from a silent one:
    # nothing removes it behind the run's back (as in the Rust processes).
    g.node.cleanup_dead_nodes_on_creation = False
    g.node.cleanup_dead_nodes_on_destruction = False
    g.service.cleanup_dead_nodes_on_open = False
    return config


def monotonic_ns():
    """CLOCK_MONOTONIC, the clock of every frame stamp (the Rust processes read the same)."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def _node_name(state):
    view = state[0]
    details = view.details
    return details.name.as_str() if details is not None else None


def dead_components(run_id, config):
    dead = []
    for state in iox2.Node.list(iox2.ServiceType.Ipc, config):
        if type(state).__name__ == "Dead":
            name = _node_name(state)
            dead.extend(c for c in COMPONENTS if name == node_name(c, run_id))
    return dead


def _describe_existing(name, config):
    """`type (size bytes, align n)` of the payload of an existing service, from its details."""
    try:
        details = iox2.Service.details(
            iox2.ServiceName.new(name), config, iox2.MessagingPattern.PublishSubscribe, iox2.ServiceType.Ipc
        )
    except Exception:  # noqa: BLE001 - any failure only means we cannot say more
        return None
    # The binding exposes the static config only in its debug text.
    found = re.search(
        r'payload:\s*TypeDetail\s*\{.*?data:\s*"([^"]*)".*?size:\s*(\d+),\s*alignment:\s*(\d+)', str(details), re.S
    )
    if found is None:
        return None
    type_name, size, align = found.groups()
    return f"{type_name} ({size} bytes, align {align})"


class Node:
    """The bridge's node in a run, and the ports it opens."""

    def __init__(self, run_id, component="simulator"):
        validate_run_id(run_id)
        self.run_id = run_id
        self.run_tag = run_tag(run_id)
        self.config = inhand_config()
        try:
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(node_name(component, run_id)))
                .config(self.config)
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:  # noqa: BLE001 - iceoryx2's own error types
            raise TransportError(f"iceoryx2 node {component} of run {run_id}: {e!r}") from e
        self._services = {}
        self._ports = []

    def _service_name(self, topic):
        return service_name(self.run_id, topic)

    def pubsub(self, topic, ctype):
        if topic in self._services:
            return self._services[topic]
        full = self._service_name(topic)
        try:
            service = (
                self.node.service_builder(iox2.ServiceName.new(full))
                .publish_subscribe(ctype)
                .max_publishers(MAX_PUBLISHERS)
                .max_subscribers(MAX_SUBSCRIBERS)
                .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
                .history_size(HISTORY_SIZE)
                .open_or_create()
            )
        except Exception as e:  # noqa: BLE001
            if "IncompatibleTypes" in repr(e):
                theirs = _describe_existing(full, self.config) or "another frame type"
                ours = f"{ctype.type_name()} ({ctypes.sizeof(ctype)} bytes, align {ctypes.alignment(ctype)})"
                raise LayoutMismatch(
                    f"frame layout mismatch on {full}: this process speaks {ours}, the run's peers speak "
                    f"{theirs}: every process of a run must be built from the same frames"
                ) from e
            raise TransportError(f"iceoryx2 service {full}: {e!r}") from e
        self._services[topic] = service
        return service

    def _event(self, component):
        full = self._service_name(wake_topic(component))
        try:
            return (
                self.node.service_builder(iox2.ServiceName.new(full))
                .event()
                .event_id_max_value(EVENT_ID_MAX_VALUE)
                .open_or_create()
            )
        except Exception as e:  # noqa: BLE001
            raise TransportError(f"iceoryx2 event {full}: {e!r}") from e

    def outbox(self, topic, ctype, consumers):
        return Outbox(self, topic, ctype, consumers)

    def inbox(self, topic, ctype):
        subscriber = self.pubsub(topic, ctype).subscriber_builder().buffer_size(SUBSCRIBER_BUFFER).create()
        self._ports.append(subscriber)
        return Inbox(subscriber)

    def notifier(self, component):
        notifier = self._event(component).notifier_builder().create()
        self._ports.append(notifier)
        return notifier

    def wake(self, component="simulator"):
        listener = self._event(component).listener_builder().create()
        self._ports.append(listener)
        return Wake(listener, self)

    def publishers(self, topic, ctype):
        return self.pubsub(topic, ctype).dynamic_config.number_of_publishers

    def close(self):
        """Drops every port and the node now (Python would leave it to the interpreter's exit)."""
        for port in reversed(self._ports):
            port.delete()
        self._ports.clear()
        self._services.clear()
        self.node = None


class Outbox:
    def __init__(self, node, topic, ctype, consumers):
        self.ctype, self.size = ctype, ctypes.sizeof(ctype)
        self.publisher = node.pubsub(topic, ctype).publisher_builder().create()
        node._ports.append(self.publisher)
        self.wake = [(c, node.notifier(c)) for c in consumers]

    def send(self, frame, wake=()):
        """Sends a copy of `frame` and wakes those consumers that are in `wake`."""
        self.publisher.send_copy(frame)
        self._notify(wake)

    def loan(self):
        """A sample of shared memory and the frame in it, zeroed, to write in place (zero-copy);
        give the sample to `send_loaned` and touch the frame no more."""
        sample = self.publisher.loan_uninit()
        ctypes.memset(sample.payload_ptr, 0, self.size)
        return sample, self.ctype.from_address(sample.payload_ptr)

    def send_loaned(self, sample, wake=()):
        """Sends a sample from `loan` and wakes those consumers that are in `wake`."""
        sample.assume_init().send()
        self._notify(wake)

    def _notify(self, wake):
        for component, notifier in self.wake:
            if component in wake:
                notifier.notify()


class Inbox:
    def __init__(self, subscriber):
        self.subscriber = subscriber

    def receive(self):
        """The next sample (its frame in shared memory: `sample.payload().contents`), or None;
        the caller deletes it when done reading."""
        return self.subscriber.receive()

    def take(self):
        """The next frame (a copy), or None."""
        sample = self.subscriber.receive()
        if sample is None:
            return None
        contents = sample.payload().contents
        frame = type(contents).from_buffer_copy(contents)
        sample.delete()
        return frame


class Wake:
    def __init__(self, listener, node):
        self.listener = listener
        self.node = node
        # How a dead peer is named (the bridge's simulator: the bridge's engines).
        self.names = BINARIES

    def wait(self, timeout_s):
        self.listener.timed_wait(iox2.Duration.from_secs_f64(max(timeout_s, 0.0)))

    def wait_until(self, timeout_s, ready, wait_first=False):
        """Calls `ready` after every wake-up (and, unless `wait_first`, once before the first)
        until it returns something other than None; None once `timeout_s` passed. Every 200 ms
        of silence it raises PeerDied if a peer died."""
        deadline = time.monotonic() + timeout_s
        next_check = time.monotonic() + DEAD_PEER_CHECK_S
        if wait_first:
            self.wait(min(timeout_s, DEAD_PEER_CHECK_S))
        while True:
            value = ready()
            if value is not None:
                return value
            now = time.monotonic()
            if now >= next_check:
                dead = dead_components(self.node.run_id, self.node.config)
                if dead:
                    raise PeerDied(dead, self.names)
                next_check = now + DEAD_PEER_CHECK_S
            if now >= deadline:
                return None
            self.wait(min(deadline, next_check) - now)
