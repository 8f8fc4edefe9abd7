//! The transport baselines of `inhand bench latency`: a ping-pong between this process and a
//! peer process (`inhand bench-peer`), with the loop's frame sizes (a `SimState` out, a
//! `JointCommand` back) and its waiting strategy (block on an event, or spin), and no
//! application logic. Once over raw iceoryx2 (publish-subscribe plus an event, zero-copy) and
//! once over a Unix-domain socket with bincode encoding.

use iceoryx2::prelude::*;
use inhand_frames::{FrameHeader, JointCommand, Pose, SimState};
use inhand_runtime::transport::{TransportError, inhand_config, monotonic_ns};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::Path;
use std::time::{Duration, Instant};

/// The ping's sequence number that tells the peer to stop.
const STOP: u64 = u64::MAX;
/// Round trips before measuring: connections, caches and the scheduler settle.
const WARM_UP: usize = 200;
/// A side that hears nothing this long gives up.
const SILENCE: Duration = Duration::from_secs(10);

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PingPongError {
    #[error("bench: iceoryx2 {what}: {reason}")]
    Iceoryx { what: &'static str, reason: String },
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("bench: unix socket {path}: {message}")]
    Socket { path: String, message: String },
    #[error("bench: the ping-pong peer did not answer within {0:?}")]
    Silent(Duration),
}

fn iox<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> PingPongError {
    move |e| PingPongError::Iceoryx { what, reason: format!("{e:?}") }
}

fn ping_frame(seq: u64) -> SimState {
    SimState {
        header: FrameHeader { seq, send_time_ns: monotonic_ns(), ..FrameHeader::ZERO },
        joint_angles_rad: [0.0; 17],
        fingertips: [inhand_frames::FingertipContact::NONE; 4],
        object_pose_palm: Pose::IDENTITY,
        tactile_time_ns: 0,
        pose_time_ns: 0,
    }
}

fn pong_frame(ping: &SimState) -> JointCommand {
    JointCommand {
        header: FrameHeader { send_time_ns: monotonic_ns(), ..ping.header },
        target_joint_angles_rad: ping.joint_angles_rad,
        reference_pose_palm: ping.object_pose_palm,
        planned_force_n: [0.0; 4],
    }
}

/// One side's iceoryx2 ports: it publishes `T` and wakes the other side, and receives `R`.
/// It waits as the loop's components do: a timed wait on its event.
struct Side<S: Service, T: std::fmt::Debug + ZeroCopySend + 'static, R: std::fmt::Debug + ZeroCopySend + 'static> {
    _node: Node<S>,
    publisher: iceoryx2::port::publisher::Publisher<S, T, ()>,
    subscriber: iceoryx2::port::subscriber::Subscriber<S, R, ()>,
    notifier: iceoryx2::port::notifier::Notifier<S>,
    listener: iceoryx2::port::listener::Listener<S>,
    spin: bool,
}

impl<S: Service, T: std::fmt::Debug + ZeroCopySend + Copy + 'static, R: std::fmt::Debug + ZeroCopySend + Copy + 'static>
    Side<S, T, R>
{
    fn open(name: &str, send: &str, receive: &str, spin: bool) -> Result<Self, PingPongError> {
        let node = NodeBuilder::new()
            .config(&inhand_config()?)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(iox("node"))?;
        let service = |topic: &str| ServiceName::new(&format!("inhand/{name}/{topic}")).map_err(iox("service name"));
        let publisher = node
            .service_builder(&service(send)?)
            .publish_subscribe::<T>()
            .open_or_create()
            .map_err(iox("publish-subscribe service"))?
            .publisher_builder()
            .create()
            .map_err(iox("publisher"))?;
        let subscriber = node
            .service_builder(&service(receive)?)
            .publish_subscribe::<R>()
            .open_or_create()
            .map_err(iox("publish-subscribe service"))?
            .subscriber_builder()
            .create()
            .map_err(iox("subscriber"))?;
        let notifier = node
            .service_builder(&service(&format!("{send}_wake"))?)
            .event()
            .event_id_max_value(inhand_runtime::transport::EVENT_ID_MAX_VALUE)
            .open_or_create()
            .map_err(iox("event service"))?
            .notifier_builder()
            .create()
            .map_err(iox("notifier"))?;
        let listener = node
            .service_builder(&service(&format!("{receive}_wake"))?)
            .event()
            .event_id_max_value(inhand_runtime::transport::EVENT_ID_MAX_VALUE)
            .open_or_create()
            .map_err(iox("event service"))?
            .listener_builder()
            .create()
            .map_err(iox("listener"))?;
        Ok(Self { _node: node, publisher, subscriber, notifier, listener, spin })
    }

    /// Until a notification, or the dead-peer check's interval, as the components wait.
    fn wait(&self) -> Result<(), PingPongError> {
        self.listener.timed_wait(|_| {}, inhand_runtime::stage::DEAD_PEER_CHECK).map(|_| ()).map_err(iox("wait"))
    }

    fn send(&self, frame: T) -> Result<(), PingPongError> {
        self.publisher.loan_uninit().map_err(iox("loan"))?.write_payload(frame).send().map_err(iox("send"))?;
        self.notifier.notify().map_err(iox("notify"))?;
        Ok(())
    }

    /// The next frame, blocking on the event (or spinning) until it comes.
    fn receive(&self) -> Result<R, PingPongError> {
        let started = Instant::now();
        loop {
            if let Some(sample) = self.subscriber.receive().map_err(iox("receive"))? {
                return Ok(*sample);
            }
            if started.elapsed() > SILENCE {
                return Err(PingPongError::Silent(SILENCE));
            }
            if self.spin {
                std::hint::spin_loop();
            } else {
                self.wait()?;
            }
        }
    }
}

/// The peer side of the iceoryx2 ping-pong: answers every ping until told to stop.
pub fn iceoryx2_peer<S: Service>(name: &str, spin: bool) -> Result<(), PingPongError> {
    let side = Side::<S, JointCommand, SimState>::open(name, "pong", "ping", spin)?;
    loop {
        let ping = side.receive()?;
        if ping.header.seq == STOP {
            return Ok(());
        }
        side.send(pong_frame(&ping))?;
    }
}

/// `cycles` round trips over iceoryx2 to a peer already started with `name`; nanoseconds each.
pub fn iceoryx2_ping<S: Service>(name: &str, cycles: usize, spin: bool) -> Result<Vec<u64>, PingPongError> {
    let side = Side::<S, SimState, JointCommand>::open(name, "ping", "pong", spin)?;
    let started = Instant::now();
    let mut rtts = Vec::with_capacity(cycles);
    let mut seq = 0;
    // Pings sent before the peer subscribed are lost: repeat the first until one is answered.
    loop {
        side.send(ping_frame(seq))?;
        side.wait()?;
        if side.subscriber.receive().map_err(iox("receive"))?.is_some() {
            break;
        }
        if started.elapsed() > SILENCE {
            return Err(PingPongError::Silent(SILENCE));
        }
    }
    for k in 0..WARM_UP + cycles {
        seq += 1;
        let t0 = monotonic_ns();
        side.send(ping_frame(seq))?;
        // Extra answers to the repeated first ping may still be queued: skip them.
        while side.receive()?.header.seq != seq {}
        let t1 = monotonic_ns();
        if k >= WARM_UP {
            rtts.push(t1 - t0);
        }
    }
    side.send(ping_frame(STOP))?;
    Ok(rtts)
}

fn socket_error(path: &Path) -> impl Fn(std::io::Error) -> PingPongError + '_ {
    move |e| PingPongError::Socket { path: path.display().to_string(), message: e.to_string() }
}

fn write_frame<T: serde::Serialize>(stream: &mut UnixStream, frame: &T, path: &Path) -> Result<(), PingPongError> {
    let bytes = bincode::serde::encode_to_vec(frame, bincode::config::standard()).expect("frames encode");
    let mut message = (bytes.len() as u32).to_le_bytes().to_vec();
    message.extend_from_slice(&bytes);
    stream.write_all(&message).map_err(socket_error(path))
}

/// Reads exactly `buf.len()` bytes; spinning, on a non-blocking socket.
fn read_exact(stream: &mut UnixStream, buf: &mut [u8], spin: bool, path: &Path) -> Result<(), PingPongError> {
    if !spin {
        return stream.read_exact(buf).map_err(socket_error(path));
    }
    let mut filled = 0;
    while filled < buf.len() {
        match stream.read(&mut buf[filled..]) {
            Ok(0) => return Err(socket_error(path)(std::io::ErrorKind::UnexpectedEof.into())),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::hint::spin_loop(),
            Err(e) => return Err(socket_error(path)(e)),
        }
    }
    Ok(())
}

fn read_frame<T: serde::de::DeserializeOwned>(
    stream: &mut UnixStream,
    spin: bool,
    path: &Path,
) -> Result<T, PingPongError> {
    let mut len = [0u8; 4];
    read_exact(stream, &mut len, spin, path)?;
    let mut bytes = vec![0u8; u32::from_le_bytes(len) as usize];
    read_exact(stream, &mut bytes, spin, path)?;
    let (frame, _) = bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
        .map_err(|e| PingPongError::Socket { path: path.display().to_string(), message: e.to_string() })?;
    Ok(frame)
}

/// The peer side of the socket ping-pong: connects to `path`, answers until told to stop.
pub fn uds_peer(path: &Path, spin: bool) -> Result<(), PingPongError> {
    let mut stream = UnixStream::connect(path).map_err(socket_error(path))?;
    stream.set_nonblocking(spin).map_err(socket_error(path))?;
    loop {
        let ping: SimState = read_frame(&mut stream, spin, path)?;
        if ping.header.seq == STOP {
            return Ok(());
        }
        write_frame(&mut stream, &pong_frame(&ping), path)?;
    }
}

/// A listening socket for [`uds_ping`]; the peer connects to its path.
pub fn uds_listen(path: &Path) -> Result<UnixListener, PingPongError> {
    let _ = std::fs::remove_file(path);
    UnixListener::bind(path).map_err(socket_error(path))
}

/// `cycles` round trips over the socket with the peer that connects to `listener`.
pub fn uds_ping(listener: &UnixListener, path: &Path, cycles: usize, spin: bool) -> Result<Vec<u64>, PingPongError> {
    let (mut stream, _) = listener.accept().map_err(socket_error(path))?;
    stream.set_nonblocking(spin).map_err(socket_error(path))?;
    let mut rtts = Vec::with_capacity(cycles);
    for k in 0..WARM_UP + cycles {
        let t0 = monotonic_ns();
        write_frame(&mut stream, &ping_frame(k as u64), path)?;
        let _pong: JointCommand = read_frame(&mut stream, spin, path)?;
        let t1 = monotonic_ns();
        if k >= WARM_UP {
            rtts.push(t1 - t0);
        }
    }
    write_frame(&mut stream, &ping_frame(STOP), path)?;
    Ok(rtts)
}
