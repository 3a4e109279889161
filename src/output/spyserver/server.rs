//! The SpyServer itself: a TCP listener on 127.0.0.1, one task per client, fed with the
//! node's frames.
//!
//! Per client: a task reads its commands and answers them; a writer task sends what waits in
//! its outbox; a synthesis thread turns each frame into the client's IQ blocks and spectrum
//! lines (CPU work stays off the runtime's two workers). Every client has a tuner of its own
//! (`can_control` = 1), so clients never disturb each other.
//!
//! Back-pressure, from the flight outwards:
//! - node → clients: a broadcast channel of [`FRAME_QUEUE_DEPTH`] frames. Sending never waits;
//!   a client more than that many frames behind loses the oldest ones, and its IQ sequence
//!   numbers jump by the blocks those frames would have made, so the client sees the loss.
//! - synthesis → socket: the outbox holds about [`OUTBOX_PERIODS`] frame periods of a client's
//!   blocks; past that the oldest IQ and FFT blocks are dropped (a gap in the sequence numbers
//!   again). Replies to commands are never dropped.
//! - a client that vanishes ends its own tasks; its thread ends at the next frame.

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Notify, broadcast};
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use super::band::{AirFrame, BandIq, BandSpectrum, SpectrumView};
use super::protocol::{
    self, ClientSync, Command, DeviceInfo, MESSAGE_HEADER_LEN, ProtocolError, format, message,
    setting, stream,
};

/// Frames a client may fall behind before it loses the oldest.
pub const FRAME_QUEUE_DEPTH: usize = 8;
/// Frame periods of blocks a client's outbox holds before it drops the oldest.
pub const OUTBOX_PERIODS: usize = 2;
/// Most IQ samples in one message.
pub const IQ_BLOCK_SAMPLES: usize = 16_384;
/// IQ decimation stage a client gets until it asks: 48 kHz.
pub const DEFAULT_IQ_DECIMATION: u32 = 6;
/// FFT display pixels a client gets until it asks.
pub const DEFAULT_DISPLAY_PIXELS: u32 = 1024;

/// The simulated device: an Airspy-class receiver sampling 3.072 MS/s (48 kHz × 64, so the
/// 48 kHz ground stations ask for is a decimation stage and needs no resampling), eight
/// decimation stages down to 24 kHz (the IQ modulator needs 4 samples a bit), 80 % of each
/// rate usable.
pub const DEVICE: DeviceInfo = DeviceInfo {
    device_type: protocol::device::AIRSPY_ONE,
    serial: 0x5354_5749,
    maximum_sample_rate: 3_072_000,
    maximum_bandwidth: 2_457_600,
    decimation_stage_count: 8,
    gain_stage_count: 22,
    maximum_gain_index: 21,
    minimum_frequency: 24_000_000,
    maximum_frequency: 1_800_000_000,
    resolution: 12,
    minimum_iq_decimation: 0,
    forced_iq_format: 0,
};

/// Sample rate of decimation stage `stage`, Hz.
pub fn stage_rate_hz(stage: u32) -> f64 {
    f64::from(DEVICE.maximum_sample_rate) / f64::from(1u32 << stage.min(31))
}

/// How the server is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SpyServerOptions {
    /// TCP port on 127.0.0.1 (0: any free port).
    pub port: u16,
    /// Where a client's IQ and FFT are tuned until it asks, Hz (the sonde's frequency).
    pub default_centre_hz: f64,
}

/// Why the server could not start.
#[derive(Debug, Error)]
pub enum SpyServerError {
    /// The port is taken or not allowed.
    #[error(
        "spyserver: cannot listen on {addr}: {source} (choose another port with \
         downlink.spyserver.port or --spyserver=PORT)"
    )]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
}

/// Where the node hands its frames to the server. Sending never waits.
#[derive(Debug, Clone)]
pub struct SpyFeed {
    frames: broadcast::Sender<Arc<AirFrame>>,
}

impl SpyFeed {
    /// Puts one frame on the air for every client.
    pub fn send(&self, frame: AirFrame) {
        // No client: nobody listens, nothing to do.
        let _ = self.frames.send(Arc::new(frame));
    }
}

/// Totals of a server's life.
#[derive(Debug, Default)]
pub struct ServerStats {
    /// Clients that connected.
    pub clients: AtomicU64,
    /// IQ messages sent.
    pub iq_blocks: AtomicU64,
    /// FFT lines sent.
    pub fft_lines: AtomicU64,
    /// Blocks dropped because a client fell behind (outbox full or frames lost).
    pub dropped_blocks: AtomicU64,
}

/// A running server.
#[derive(Debug)]
pub struct SpyServer {
    addr: SocketAddr,
    feed: SpyFeed,
    /// Ends the accept loop (and with it its sender of frames).
    stop_accepting: CancellationToken,
    /// Cuts every client at once, whatever it still had to get.
    stop: CancellationToken,
    tasks: TaskTracker,
    stats: Arc<ServerStats>,
}

impl SpyServer {
    /// Listens on 127.0.0.1:`port` and serves until [`SpyServer::close`].
    pub async fn start(options: &SpyServerOptions) -> Result<SpyServer, SpyServerError> {
        let addr = SocketAddr::from((Ipv4Addr::LOCALHOST, options.port));
        let listener = TcpListener::bind(addr)
            .await
            .map_err(|source| SpyServerError::Bind { addr, source })?;
        let addr = listener
            .local_addr()
            .map_err(|source| SpyServerError::Bind { addr, source })?;
        let (frames, _) = broadcast::channel(FRAME_QUEUE_DEPTH);
        let feed = SpyFeed { frames };
        let stop = CancellationToken::new();
        let stop_accepting = CancellationToken::new();
        let tasks = TaskTracker::new();
        let stats = Arc::new(ServerStats::default());
        let defaults = ClientSettings::new(options.default_centre_hz);
        tasks.spawn(accept_loop(
            listener,
            feed.clone(),
            stop_accepting.clone(),
            stop.clone(),
            tasks.clone(),
            stats.clone(),
            defaults,
        ));
        tracing::info!(
            "spyserver: listening on {addr} (simulated Airspy, {} MS/s / 2^0..{}, IQ and FFT)",
            f64::from(DEVICE.maximum_sample_rate) / 1e6,
            DEVICE.decimation_stage_count - 1
        );
        Ok(SpyServer {
            addr,
            feed,
            stop_accepting,
            stop,
            tasks,
            stats,
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The feed to hand frames to.
    pub fn feed(&self) -> SpyFeed {
        self.feed.clone()
    }

    /// Totals so far.
    pub fn stats(&self) -> &ServerStats {
        &self.stats
    }

    /// Stops listening, lets every client get the blocks of the frames already sent, then
    /// disconnects them: within 2 s, after which they are cut.
    pub async fn close(self) {
        // The last senders of frames go: each client's thread finishes what is queued, then
        // its writer sends what is left and closes.
        self.stop_accepting.cancel();
        drop(self.feed);
        self.tasks.close();
        if tokio::time::timeout(Duration::from_secs(2), self.tasks.wait())
            .await
            .is_err()
        {
            tracing::warn!("spyserver: clients took over 2 s to finish; cutting them");
            self.stop.cancel();
            let _ = tokio::time::timeout(Duration::from_secs(1), self.tasks.wait()).await;
        }
        let s = &self.stats;
        tracing::info!(
            "spyserver: closed; {} clients, {} IQ blocks, {} FFT lines sent, {} blocks dropped",
            s.clients.load(Ordering::Relaxed),
            s.iq_blocks.load(Ordering::Relaxed),
            s.fft_lines.load(Ordering::Relaxed),
            s.dropped_blocks.load(Ordering::Relaxed)
        );
    }
}

async fn accept_loop(
    listener: TcpListener,
    feed: SpyFeed,
    stop_accepting: CancellationToken,
    stop: CancellationToken,
    tasks: TaskTracker,
    stats: Arc<ServerStats>,
    defaults: ClientSettings,
) {
    loop {
        let accepted = tokio::select! {
            _ = stop_accepting.cancelled() => break,
            a = listener.accept() => a,
        };
        match accepted {
            Ok((socket, peer)) => {
                let id = stats.clients.fetch_add(1, Ordering::Relaxed) + 1;
                tracing::info!("spyserver: client {id} connected from {peer}");
                let _ = socket.set_nodelay(true);
                tasks.spawn(serve_client(
                    socket,
                    id,
                    feed.frames.subscribe(),
                    stop.child_token(),
                    stats.clone(),
                    defaults.clone(),
                ));
            }
            // Out of file descriptors and the like: keep serving the clients there are.
            Err(e) => {
                tracing::warn!("spyserver: accept failed: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}

/// A client's settings, as its commands left them.
#[derive(Debug, Clone, PartialEq)]
struct ClientSettings {
    name: String,
    mode: u32,
    streaming: bool,
    gain: u32,
    iq_format: u32,
    iq_frequency: u32,
    iq_decimation: u32,
    fft_format: u32,
    fft_frequency: u32,
    fft_decimation: u32,
    fft_db_offset: i32,
    fft_db_range: u32,
    fft_pixels: u32,
}

impl ClientSettings {
    fn new(centre_hz: f64) -> ClientSettings {
        let f = centre_hz.round().clamp(
            f64::from(DEVICE.minimum_frequency),
            f64::from(DEVICE.maximum_frequency),
        ) as u32;
        ClientSettings {
            name: String::new(),
            mode: stream::IQ,
            streaming: false,
            gain: 10,
            iq_format: format::INT16,
            iq_frequency: f,
            iq_decimation: DEFAULT_IQ_DECIMATION,
            fft_format: format::UINT8,
            fft_frequency: f,
            fft_decimation: 0,
            fft_db_offset: 0,
            fft_db_range: 127,
            fft_pixels: DEFAULT_DISPLAY_PIXELS,
        }
    }

    /// Applies a setting. `Ok(true)`: the tuning changed and the client gets a new sync.
    /// `Err`: why the value was ignored (the protocol has no error reply; the old value stays).
    fn apply(&mut self, kind: u32, value: u32) -> Result<bool, String> {
        let frequency = |v: u32| {
            if (DEVICE.minimum_frequency..=DEVICE.maximum_frequency).contains(&v) {
                Ok(v)
            } else {
                Err(format!(
                    "outside the device's {}..={} Hz",
                    DEVICE.minimum_frequency, DEVICE.maximum_frequency
                ))
            }
        };
        let stage = |v: u32| {
            if (DEVICE.minimum_iq_decimation..DEVICE.decimation_stage_count).contains(&v) {
                Ok(v)
            } else {
                Err(format!(
                    "decimation stages are {}..{}",
                    DEVICE.minimum_iq_decimation, DEVICE.decimation_stage_count
                ))
            }
        };
        match kind {
            setting::STREAMING_MODE => {
                if value & !(stream::IQ | stream::FFT | stream::AF) != 0 || value == 0 {
                    return Err("not a streaming mode".into());
                }
                if value & stream::AF != 0 {
                    tracing::debug!("spyserver: audio streams are not served; IQ and FFT are");
                }
                self.mode = value;
            }
            setting::STREAMING_ENABLED => self.streaming = value != 0,
            setting::GAIN => {
                if value > DEVICE.maximum_gain_index {
                    return Err(format!(
                        "gain indices are 0..={}",
                        DEVICE.maximum_gain_index
                    ));
                }
                self.gain = value;
                return Ok(true);
            }
            setting::IQ_FORMAT => {
                if protocol::iq_message_type(value).is_none() {
                    return Err("IQ formats served: 1 (uint8), 2 (int16), 4 (float)".into());
                }
                self.iq_format = value;
            }
            setting::IQ_FREQUENCY => {
                self.iq_frequency = frequency(value)?;
                return Ok(true);
            }
            setting::IQ_DECIMATION => {
                self.iq_decimation = stage(value)?;
                return Ok(true);
            }
            setting::FFT_FORMAT => {
                if value != format::UINT8 {
                    return Err("the FFT format served is 1 (uint8)".into());
                }
                self.fft_format = value;
            }
            setting::FFT_FREQUENCY => {
                self.fft_frequency = frequency(value)?;
                return Ok(true);
            }
            setting::FFT_DECIMATION => {
                self.fft_decimation = stage(value)?;
                return Ok(true);
            }
            setting::FFT_DB_OFFSET => {
                let v = value as i32;
                if v.abs() > protocol::MAX_FFT_DB_OFFSET {
                    return Err(format!(
                        "offsets are within ±{}",
                        protocol::MAX_FFT_DB_OFFSET
                    ));
                }
                self.fft_db_offset = v;
            }
            setting::FFT_DB_RANGE => {
                if !(protocol::MIN_FFT_DB_RANGE..=protocol::MAX_FFT_DB_RANGE).contains(&value) {
                    return Err(format!(
                        "ranges are {}..={} dB",
                        protocol::MIN_FFT_DB_RANGE,
                        protocol::MAX_FFT_DB_RANGE
                    ));
                }
                self.fft_db_range = value;
            }
            setting::FFT_DISPLAY_PIXELS => {
                if !(protocol::MIN_DISPLAY_PIXELS..=protocol::MAX_DISPLAY_PIXELS).contains(&value) {
                    return Err(format!(
                        "display pixels are {}..={}",
                        protocol::MIN_DISPLAY_PIXELS,
                        protocol::MAX_DISPLAY_PIXELS
                    ));
                }
                self.fft_pixels = value;
            }
            // Digital gain scales what the levels already fix: accepted, no effect.
            setting::IQ_DIGITAL_GAIN => {}
            _ => return Err("unknown setting".into()),
        }
        Ok(false)
    }

    fn sync(&self) -> ClientSync {
        ClientSync {
            can_control: 1,
            gain: self.gain,
            device_center_frequency: self.iq_frequency,
            iq_center_frequency: self.iq_frequency,
            fft_center_frequency: self.fft_frequency,
            minimum_iq_center_frequency: DEVICE.minimum_frequency,
            maximum_iq_center_frequency: DEVICE.maximum_frequency,
            minimum_fft_center_frequency: DEVICE.minimum_frequency,
            maximum_fft_center_frequency: DEVICE.maximum_frequency,
        }
    }

    fn spectrum_view(&self) -> SpectrumView {
        SpectrumView {
            rate_hz: stage_rate_hz(self.fft_decimation),
            centre_hz: f64::from(self.fft_frequency),
            pixels: self.fft_pixels,
            db_offset: self.fft_db_offset,
            db_range: self.fft_db_range,
        }
    }
}

/// Messages waiting for a client's socket: replies first, never dropped; then blocks, the
/// oldest dropped past the cap.
#[derive(Debug, Default)]
struct Outbox {
    inner: Mutex<OutboxInner>,
    ready: Notify,
}

#[derive(Debug, Default)]
struct OutboxInner {
    replies: std::collections::VecDeque<Vec<u8>>,
    blocks: std::collections::VecDeque<Vec<u8>>,
    block_bytes: usize,
    dropped: u64,
    closed: bool,
}

impl Outbox {
    fn reply(&self, message: Vec<u8>) {
        self.inner.lock().unwrap().replies.push_back(message);
        self.ready.notify_one();
    }

    /// Queues blocks; returns how many old ones were dropped to stay within `cap_bytes`.
    fn blocks(&self, messages: Vec<Vec<u8>>, cap_bytes: usize) -> u64 {
        let mut o = self.inner.lock().unwrap();
        for m in messages {
            o.block_bytes += m.len();
            o.blocks.push_back(m);
        }
        let mut dropped = 0;
        while o.block_bytes > cap_bytes && o.blocks.len() > 1 {
            if let Some(m) = o.blocks.pop_front() {
                o.block_bytes -= m.len();
                dropped += 1;
            }
        }
        o.dropped += dropped;
        drop(o);
        self.ready.notify_one();
        dropped
    }

    fn close(&self) {
        self.inner.lock().unwrap().closed = true;
        self.ready.notify_one();
    }

    async fn next(&self) -> Option<Vec<u8>> {
        loop {
            {
                let mut o = self.inner.lock().unwrap();
                if let Some(m) = o.replies.pop_front() {
                    return Some(m);
                }
                if let Some(m) = o.blocks.pop_front() {
                    o.block_bytes -= m.len();
                    return Some(m);
                }
                if o.closed {
                    return None;
                }
            }
            // notify_one keeps a permit when nobody waits, so a push between the check and
            // here is not missed.
            self.ready.notified().await;
        }
    }
}

async fn serve_client(
    socket: TcpStream,
    id: u64,
    frames: broadcast::Receiver<Arc<AirFrame>>,
    done: CancellationToken,
    stats: Arc<ServerStats>,
    defaults: ClientSettings,
) {
    let (mut rd, mut wr) = socket.into_split();
    let outbox = Arc::new(Outbox::default());
    let settings = Arc::new(Mutex::new(defaults));
    let synth = {
        let (outbox, settings, done, stats) = (
            outbox.clone(),
            settings.clone(),
            done.clone(),
            stats.clone(),
        );
        std::thread::Builder::new()
            .name(format!("spyserver-{id}"))
            .spawn(move || {
                synthesise(id, frames, &settings, &outbox, &done, &stats);
                // Nothing more will come: the writer sends what is left, then ends.
                outbox.close();
            })
    };
    if let Err(e) = synth {
        tracing::warn!("spyserver: client {id}: cannot start its synthesis thread: {e}");
        return;
    }
    let writer = {
        let (outbox, done) = (outbox.clone(), done.clone());
        tokio::spawn(async move {
            loop {
                let m = tokio::select! {
                    _ = done.cancelled() => break,
                    m = outbox.next() => m,
                };
                let Some(m) = m else { break };
                if let Err(e) = wr.write_all(&m).await {
                    tracing::debug!("spyserver: client {id}: write failed: {e}");
                    break;
                }
            }
            done.cancel();
        })
    };
    let why = loop {
        let command = tokio::select! {
            _ = done.cancelled() => break "closed".to_owned(),
            c = read_command(&mut rd) => c,
        };
        match command {
            Ok(Some(c)) => handle(id, c, &settings, &outbox),
            Ok(None) => break "the client closed the connection".to_owned(),
            Err(e) => break e,
        }
    };
    done.cancel();
    let _ = writer.await;
    let dropped = outbox.inner.lock().unwrap().dropped;
    let name = settings.lock().unwrap().name.clone();
    tracing::info!("spyserver: client {id} ({name}) left: {why}; {dropped} blocks dropped");
}

/// One command, `None` at a clean end of the stream, or why the connection is given up.
async fn read_command(rd: &mut tokio::net::tcp::OwnedReadHalf) -> Result<Option<Command>, String> {
    let mut header = [0u8; protocol::COMMAND_HEADER_LEN];
    match rd.read_exact(&mut header).await {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(format!("read failed: {e}")),
    }
    let (kind, len) = protocol::decode_command_header(header).map_err(|e| e.to_string())?;
    let mut body = vec![0u8; len];
    rd.read_exact(&mut body)
        .await
        .map_err(|e| format!("read failed inside a command: {e}"))?;
    protocol::decode_command(kind, &body)
        .map(Some)
        .map_err(|e: ProtocolError| e.to_string())
}

fn handle(id: u64, command: Command, settings: &Mutex<ClientSettings>, outbox: &Outbox) {
    match command {
        Command::Hello { name, .. } => {
            tracing::info!("spyserver: client {id} is {name:?}");
            let mut s = settings.lock().unwrap();
            s.name = name;
            outbox.reply(protocol::encode_message(
                message::DEVICE_INFO,
                stream::STATUS,
                0,
                &DEVICE.encode(),
            ));
            outbox.reply(sync_message(&s));
        }
        Command::SetSetting { setting, value } => {
            let mut s = settings.lock().unwrap();
            match s.apply(setting, value) {
                Ok(true) => outbox.reply(sync_message(&s)),
                Ok(false) => {}
                Err(why) => tracing::info!(
                    "spyserver: client {id}: setting {setting} = {value} ignored: {why}"
                ),
            }
        }
        Command::Ping => {
            outbox.reply(protocol::encode_message(
                message::PONG,
                stream::STATUS,
                0,
                &[],
            ));
        }
        Command::GetSetting { setting } => {
            tracing::debug!("spyserver: client {id}: get-setting {setting} is not answered");
        }
        Command::Unknown { kind } => {
            tracing::debug!("spyserver: client {id}: unknown command {kind} ignored");
        }
    }
}

fn sync_message(s: &ClientSettings) -> Vec<u8> {
    protocol::encode_message(message::CLIENT_SYNC, stream::STATUS, 0, &s.sync().encode())
}

/// The client's synthesis thread: one frame in, its IQ blocks and FFT lines out.
fn synthesise(
    id: u64,
    mut frames: broadcast::Receiver<Arc<AirFrame>>,
    settings: &Mutex<ClientSettings>,
    outbox: &Outbox,
    done: &CancellationToken,
    stats: &ServerStats,
) {
    let mut iq: Option<BandIq> = None;
    let mut fft: Option<BandSpectrum> = None;
    let (mut iq_seq, mut fft_seq) = (0u32, 0u32);
    let mut samples = Vec::new();
    let mut lines = Vec::new();
    let seed = 0x5350_5953_u64 ^ (id << 32);
    loop {
        let frame = match frames.blocking_recv() {
            Ok(f) => f,
            Err(broadcast::error::RecvError::Lagged(n)) => {
                // What those frames would have made is lost: the client sees the jump.
                let s = settings.lock().unwrap().clone();
                let per_frame =
                    (stage_rate_hz(s.iq_decimation) as usize).div_ceil(IQ_BLOCK_SAMPLES);
                iq_seq = iq_seq.wrapping_add((n as usize * per_frame) as u32);
                stats
                    .dropped_blocks
                    .fetch_add(n * per_frame as u64, Ordering::Relaxed);
                tracing::warn!("spyserver: client {id} fell {n} frames behind; they are lost");
                continue;
            }
            Err(broadcast::error::RecvError::Closed) => break,
        };
        if done.is_cancelled() {
            break;
        }
        let s = settings.lock().unwrap().clone();
        if !s.streaming {
            iq = None;
            fft = None;
            continue;
        }
        let mut messages = Vec::new();
        let mut period_bytes = 0;
        if s.mode & stream::IQ != 0 {
            let rate = stage_rate_hz(s.iq_decimation);
            let centre = f64::from(s.iq_frequency);
            let band = match &mut iq {
                Some(b) if b.rate_hz() == rate && b.centre_hz() == centre => b,
                _ => iq.insert(BandIq::new(rate, centre, seed)),
            };
            samples.clear();
            band.push(&frame, &mut samples);
            let kind = protocol::iq_message_type(s.iq_format).unwrap_or(message::INT16_IQ);
            let mut body = Vec::new();
            for block in samples.chunks(IQ_BLOCK_SAMPLES) {
                body.clear();
                protocol::encode_iq(s.iq_format, block, &mut body);
                messages.push(protocol::encode_message(kind, stream::IQ, iq_seq, &body));
                iq_seq = iq_seq.wrapping_add(1);
            }
            period_bytes += rate as usize * protocol::iq_sample_bytes(s.iq_format);
            stats.iq_blocks.fetch_add(
                samples.len().div_ceil(IQ_BLOCK_SAMPLES) as u64,
                Ordering::Relaxed,
            );
        }
        if s.mode & stream::FFT != 0 {
            let view = s.spectrum_view();
            let band = match &mut fft {
                Some(b) if *b.view() == view => b,
                _ => fft.insert(BandSpectrum::new(view, seed ^ 0xFF7)),
            };
            lines.clear();
            band.push(&frame, &mut lines);
            for line in &lines {
                messages.push(protocol::encode_message(
                    message::UINT8_FFT,
                    stream::FFT,
                    fft_seq,
                    line,
                ));
                fft_seq = fft_seq.wrapping_add(1);
                period_bytes += MESSAGE_HEADER_LEN + line.len();
            }
            stats
                .fft_lines
                .fetch_add(lines.len() as u64, Ordering::Relaxed);
        }
        let cap = OUTBOX_PERIODS * period_bytes.max(1 << 16);
        let dropped = outbox.blocks(messages, cap);
        if dropped > 0 {
            stats.dropped_blocks.fetch_add(dropped, Ordering::Relaxed);
            tracing::debug!("spyserver: client {id} is slow: {dropped} old blocks dropped");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_devices_stages_give_48_khz_exactly_and_2_5_mhz_class_at_the_top() {
        assert_eq!(stage_rate_hz(DEFAULT_IQ_DECIMATION), 48_000.0);
        assert_eq!(stage_rate_hz(5), 96_000.0);
        assert_eq!(stage_rate_hz(0), 3_072_000.0);
        assert_eq!(stage_rate_hz(DEVICE.decimation_stage_count - 1), 24_000.0);
        assert_eq!(
            f64::from(DEVICE.maximum_bandwidth),
            0.8 * f64::from(DEVICE.maximum_sample_rate)
        );
    }

    #[test]
    fn settings_out_of_range_are_ignored_with_the_reason_and_tuning_asks_for_a_sync() {
        let mut s = ClientSettings::new(402.5e6);
        assert_eq!(s.apply(setting::IQ_FREQUENCY, 401_000_000), Ok(true));
        assert_eq!(s.iq_frequency, 401_000_000);
        let e = s.apply(setting::IQ_DECIMATION, 8).unwrap_err();
        assert!(e.contains("0..8"), "{e}");
        assert_eq!(s.iq_decimation, DEFAULT_IQ_DECIMATION);
        assert!(s.apply(setting::IQ_FORMAT, format::INT24).is_err());
        assert_eq!(s.apply(setting::IQ_FORMAT, format::UINT8), Ok(false));
        assert!(s.apply(setting::FFT_DISPLAY_PIXELS, 99).is_err());
        assert_eq!(s.apply(setting::FFT_DB_OFFSET, (-20i32) as u32), Ok(false));
        assert_eq!(s.fft_db_offset, -20);
        assert!(s.apply(setting::STREAMING_MODE, 8).is_err());
        assert_eq!(s.apply(setting::STREAMING_MODE, 5), Ok(false));
        assert_eq!(s.sync().iq_center_frequency, 401_000_000);
    }

    #[test]
    fn a_full_outbox_drops_its_oldest_blocks_but_never_a_reply() {
        let o = Outbox::default();
        o.reply(vec![0; 10]);
        let dropped = o.blocks((0..5u8).map(|i| vec![i; 100]).collect(), 250);
        assert_eq!(dropped, 3);
        let inner = o.inner.lock().unwrap();
        assert_eq!(inner.replies.len(), 1);
        assert_eq!(inner.blocks.front().unwrap()[0], 3, "the newest two stay");
    }

    #[test]
    fn a_client_frames_behind_loses_the_oldest_and_its_sequence_numbers_say_how_many_blocks() {
        let (tx, rx) = broadcast::channel(FRAME_QUEUE_DEPTH);
        let frame = Arc::new(AirFrame {
            sonde: 0,
            frequency_hz: 402.5e6,
            on_air: Some(vec![0x55u8; 320].into()),
            snr_db: None,
            bandwidth_hz: 10_000.0,
        });
        // 20 frames before the client's thread reads one: 12 are gone.
        for _ in 0..20 {
            tx.send(frame.clone()).unwrap();
        }
        drop(tx);
        let mut settings = ClientSettings::new(402.5e6);
        settings.streaming = true;
        let (settings, outbox, stats) = (
            Mutex::new(settings),
            Outbox::default(),
            ServerStats::default(),
        );
        synthesise(1, rx, &settings, &outbox, &CancellationToken::new(), &stats);
        let blocks = &outbox.inner.lock().unwrap().blocks;
        let seq: Vec<u32> = blocks
            .iter()
            .map(|m| protocol::MessageHeader::decode(m[..MESSAGE_HEADER_LEN].try_into().unwrap()))
            .map(|h| h.sequence)
            .collect();
        // 48 kHz: three blocks a period. 12 periods were lost before the thread read; of the
        // 8 made, the outbox (nobody drains it here) keeps the newest two periods' worth.
        let per_period = 48_000usize.div_ceil(IQ_BLOCK_SAMPLES) as u32;
        let last = 20 * per_period - 1;
        assert_eq!(
            *seq.last().unwrap(),
            last,
            "every block lost still took its number"
        );
        assert!(seq.windows(2).all(|w| w[1] == w[0] + 1), "{seq:?}");
        assert!(seq[0] >= 12 * per_period && seq.len() <= 2 * per_period as usize);
        assert_eq!(
            stats.dropped_blocks.load(Ordering::Relaxed),
            u64::from(last + 1) - seq.len() as u64
        );
    }

    /// What `ss_iq` and `ss_power` (the public command-line clients) send, in their order,
    /// and what they then rely on: `ss_iq -f 402500000 -s 48000` picks the smallest rate at
    /// or above 48 kHz among maximum/2^s (an exact stage here, so no resampling) after first
    /// setting stage 5; `ss_power` streams FFT+IQ, asks for 32768 pixels at stage 0 and puts
    /// pixel i at centre − 0.4·rate + i·0.8·rate/pixels.
    mod public_clients {
        use std::io::{Read, Write};
        use std::net::{SocketAddr, TcpStream};
        use std::time::Duration;

        use super::super::*;
        use crate::output::spyserver::protocol::{Command, MessageHeader, encode_command};

        fn send(s: &mut TcpStream, c: Command) {
            s.write_all(&encode_command(&c)).unwrap();
        }

        fn set(s: &mut TcpStream, setting: u32, value: u32) {
            send(s, Command::SetSetting { setting, value });
        }

        fn next(s: &mut TcpStream) -> (MessageHeader, Vec<u8>) {
            let mut h = [0u8; MESSAGE_HEADER_LEN];
            s.read_exact(&mut h).unwrap();
            let h = MessageHeader::decode(&h);
            let mut body = vec![0; h.body_len as usize];
            s.read_exact(&mut body).unwrap();
            (h, body)
        }

        fn hello(addr: SocketAddr) -> (TcpStream, DeviceInfo) {
            let mut s = TcpStream::connect(addr).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            send(
                &mut s,
                Command::Hello {
                    version: protocol::PROTOCOL_VERSION,
                    name: "gr-osmosdr".into(),
                },
            );
            let (h, body) = next(&mut s);
            assert_eq!(h.message_type, message::DEVICE_INFO);
            let (h, _) = next(&mut s);
            assert_eq!(h.message_type, message::CLIENT_SYNC);
            (s, DeviceInfo::decode(&body).unwrap())
        }

        fn ss_iq(addr: SocketAddr) -> (u32, usize) {
            let (mut s, d) = hello(addr);
            set(&mut s, setting::STREAMING_MODE, stream::IQ);
            set(&mut s, setting::IQ_DIGITAL_GAIN, 0);
            set(&mut s, setting::IQ_FORMAT, format::INT16);
            let stage = (0..d.decimation_stage_count)
                .filter(|i| d.maximum_sample_rate >> i >= 48_000)
                .max()
                .unwrap();
            assert_eq!(d.maximum_sample_rate >> stage, 48_000, "an exact match");
            set(&mut s, setting::IQ_DECIMATION, 5);
            set(&mut s, setting::IQ_FORMAT, format::INT16);
            set(&mut s, setting::IQ_FREQUENCY, 402_500_000);
            set(&mut s, setting::IQ_FORMAT, format::INT16);
            set(&mut s, setting::IQ_DECIMATION, stage);
            set(&mut s, setting::IQ_FORMAT, format::INT16);
            set(&mut s, setting::GAIN, 20);
            set(&mut s, setting::STREAMING_ENABLED, 1);
            let mut samples = 0;
            while samples < 48_000 {
                let (h, body) = next(&mut s);
                if h.message_type == message::INT16_IQ {
                    samples += body.len() / 4;
                }
            }
            (d.maximum_sample_rate >> stage, samples)
        }

        fn ss_power(addr: SocketAddr) -> f64 {
            let (mut s, d) = hello(addr);
            let bins = 32_768;
            set(&mut s, setting::STREAMING_MODE, stream::IQ | stream::FFT);
            set(&mut s, setting::FFT_DISPLAY_PIXELS, bins);
            set(&mut s, setting::FFT_DB_OFFSET, 0);
            set(&mut s, setting::FFT_DB_RANGE, 0x7F);
            set(&mut s, setting::IQ_DIGITAL_GAIN, 0);
            set(&mut s, setting::FFT_FORMAT, format::UINT8);
            set(&mut s, setting::IQ_FORMAT, format::INT16);
            set(&mut s, setting::FFT_DECIMATION, 5);
            set(&mut s, setting::FFT_FREQUENCY, 401_525_000);
            set(&mut s, setting::IQ_FREQUENCY, 401_525_000);
            set(&mut s, setting::FFT_DECIMATION, 0);
            set(&mut s, setting::GAIN, 20);
            set(&mut s, setting::STREAMING_ENABLED, 1);
            let mut sums = vec![0u64; bins as usize];
            let mut lines = 0;
            while lines < 10 {
                let (h, body) = next(&mut s);
                if h.message_type == message::UINT8_FFT {
                    assert_eq!(body.len(), bins as usize);
                    for (a, v) in sums.iter_mut().zip(&body) {
                        *a += u64::from(*v);
                    }
                    lines += 1;
                }
            }
            let rate = f64::from(d.maximum_sample_rate);
            let step = rate * 0.8 / f64::from(bins);
            let (peak, _) = sums.iter().enumerate().max_by_key(|(_, v)| **v).unwrap();
            401_525_000.0 - rate * 0.4 + step * peak as f64
        }

        #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
        async fn ss_iq_gets_48_khz_and_ss_power_sees_the_sonde_where_it_is() {
            let server = SpyServer::start(&SpyServerOptions {
                port: 0,
                default_centre_hz: 402.5e6,
            })
            .await
            .unwrap();
            let addr = server.local_addr();
            let iq = tokio::task::spawn_blocking(move || ss_iq(addr));
            let power = tokio::task::spawn_blocking(move || ss_power(addr));
            let feed = server.feed();
            let on_air: std::sync::Arc<[u8]> = vec![0x55u8; 320].into();
            let started = std::time::Instant::now();
            while !(iq.is_finished() && power.is_finished()) {
                assert!(
                    started.elapsed() < Duration::from_secs(30),
                    "the clients hang"
                );
                feed.send(AirFrame {
                    sonde: 0,
                    frequency_hz: 402.5e6,
                    on_air: Some(on_air.clone()),
                    snr_db: Some(20.0),
                    bandwidth_hz: 10_000.0,
                });
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
            let (rate, samples) = iq.await.unwrap();
            let peak_hz = power.await.unwrap();
            println!("ss_iq: {samples} samples at {rate} Hz; ss_power: peak at {peak_hz:.0} Hz");
            assert!((peak_hz - 402.5e6).abs() < 3_000.0, "{peak_hz}");
            server.close().await;
        }
    }
}
