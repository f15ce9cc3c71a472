//! The live view: the SDK's Foxglove WebSocket server on a run's context, so that a connected
//! Foxglove app receives the same channels and messages as the MCAP file while they are logged.
//!
//! The server only forwards what is logged after a client subscribes. So that a client that
//! joins late (or after the run, while the server lingers) still sees the scene, every
//! `foxglove.SceneUpdate` channel keeps the newest version of each entity (a [`Latch`]) and sends
//! them to each new subscriber. [`Wakeup`] lets a caller wait, without polling, for a subscriber
//! or for any other event it notifies (e.g. Ctrl-C).

use super::error::LogError;
use foxglove::messages::{SceneEntity, SceneUpdate};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Channel, ChannelId, Context, PartialMetadata, WebSocketServerHandle};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Messages queued per client before the oldest are dropped (the SDK's default is 1024; a plan
/// logs about four messages per iteration, thousands per second).
const BACKLOG: usize = 1 << 15;

/// A notification that threads can wait for: every [`Wakeup::notify`] wakes the waiters, which
/// then re-check their condition.
#[derive(Debug, Default)]
pub struct Wakeup {
    events: Mutex<u64>,
    cv: Condvar,
}

impl Wakeup {
    /// A new wakeup, shared.
    pub fn new() -> Arc<Wakeup> {
        Arc::new(Wakeup::default())
    }

    /// Wakes every waiter.
    pub fn notify(&self) {
        *self.events.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        self.cv.notify_all();
    }

    /// Blocks while `waiting()` is true, at most `timeout` (forever for `None`); returns whether
    /// the wait ended because `waiting()` became false. `waiting` is checked after every
    /// notification, so whatever it reads must be changed before [`Wakeup::notify`] is called.
    pub fn wait_while(&self, timeout: Option<Duration>, mut waiting: impl FnMut() -> bool) -> bool {
        let deadline = timeout.map(|t| Instant::now() + t);
        let mut guard = self.events.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if !waiting() {
                return true;
            }
            match deadline {
                None => guard = self.cv.wait(guard).unwrap_or_else(PoisonError::into_inner),
                Some(d) => {
                    let now = Instant::now();
                    if now >= d {
                        return false;
                    }
                    guard = self.cv.wait_timeout(guard, d - now).unwrap_or_else(PoisonError::into_inner).0;
                }
            }
        }
    }
}

/// The newest version of every entity of a scene channel, and the time it was logged at; kept
/// only once a live server serves the channel.
pub(crate) struct Latch {
    channel: Arc<Channel<SceneUpdate>>,
    enabled: AtomicBool,
    state: Mutex<(u64, BTreeMap<String, SceneEntity>)>,
}

impl Latch {
    /// A latch for `channel`, off until a live server registers it.
    pub(crate) fn new(channel: Arc<Channel<SceneUpdate>>) -> Arc<Latch> {
        Arc::new(Latch { channel, enabled: AtomicBool::new(false), state: Mutex::default() })
    }

    /// Applies `update` as Foxglove does: deletions first, then entities replace by id.
    pub(crate) fn apply(&self, time_ns: u64, update: &SceneUpdate) {
        if !self.enabled.load(Ordering::Relaxed) {
            return;
        }
        let mut st = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        st.0 = st.0.max(time_ns);
        for d in &update.deletions {
            match d.r#type() {
                foxglove::messages::scene_entity_deletion::Type::All => st.1.clear(),
                foxglove::messages::scene_entity_deletion::Type::MatchingId => {
                    st.1.remove(&d.id);
                }
            }
        }
        for e in &update.entities {
            st.1.insert(e.id.clone(), e.clone());
        }
    }

    fn send_to(&self, sink: foxglove::SinkId) {
        let st = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        if st.1.is_empty() {
            return;
        }
        let update = SceneUpdate { deletions: Vec::new(), entities: st.1.values().cloned().collect() };
        self.channel.log_with_meta_to_sink(&update, PartialMetadata::with_log_time(st.0), Some(sink));
    }
}

/// What the server's callbacks share with the run.
struct LiveState {
    wakeup: Arc<Wakeup>,
    subscriptions: AtomicUsize,
    latches: Mutex<HashMap<ChannelId, Arc<Latch>>>,
    /// The clients (sinks) subscribed to each channel now.
    subscribers: Mutex<HashSet<(ChannelId, foxglove::SinkId)>>,
}

impl ServerListener for LiveState {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        // The SDK calls this after the subscription is active: what is logged from now on
        // reaches the client, and the latched entities bring it up to date.
        let latch = self.latches.lock().unwrap_or_else(PoisonError::into_inner).get(&channel.id()).cloned();
        if let Some(sink) = client.sink_id() {
            if let Some(l) = latch {
                l.send_to(sink);
            }
            self.subscribers.lock().unwrap_or_else(PoisonError::into_inner).insert((channel.id(), sink));
        }
        self.subscriptions.fetch_add(1, Ordering::SeqCst);
        self.wakeup.notify();
    }

    fn on_unsubscribe(&self, client: Client, channel: ChannelView) {
        if let Some(sink) = client.sink_id() {
            self.subscribers.lock().unwrap_or_else(PoisonError::into_inner).remove(&(channel.id(), sink));
        }
    }
}

/// A running live server.
pub(crate) struct Live {
    handle: Option<WebSocketServerHandle>,
    addr: SocketAddr,
    state: Arc<LiveState>,
}

impl Live {
    pub(crate) fn start(ctx: &Arc<Context>, addr: SocketAddr, wakeup: Arc<Wakeup>) -> Result<Live, LogError> {
        let state = Arc::new(LiveState {
            wakeup,
            subscriptions: AtomicUsize::new(0),
            latches: Mutex::default(),
            subscribers: Mutex::default(),
        });
        let handle = ctx
            .websocket_server()
            .name(concat!("contactplan ", env!("CARGO_PKG_VERSION")))
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(BACKLOG)
            .listener(state.clone())
            .start_blocking()
            .map_err(|cause| LogError::Serve { addr: addr.to_string(), cause })?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(Live { handle: Some(handle), addr, state })
    }

    pub(crate) fn addr(&self) -> SocketAddr {
        self.addr
    }

    pub(crate) fn subscriptions(&self) -> usize {
        self.state.subscriptions.load(Ordering::SeqCst)
    }

    /// Sends every latched scene to every client subscribed to it now (after a run, so that a
    /// client whose queue overflowed during the run, dropping messages, still shows the end).
    pub(crate) fn resend(&self) {
        let latches = self.state.latches.lock().unwrap_or_else(PoisonError::into_inner).clone();
        let subscribers = self.state.subscribers.lock().unwrap_or_else(PoisonError::into_inner).clone();
        for (channel, sink) in subscribers {
            if let Some(l) = latches.get(&channel) {
                l.send_to(sink);
            }
        }
    }

    /// Serves `latch`'s entities to new subscribers of its channel from now on.
    pub(crate) fn register(&self, latch: &Arc<Latch>) {
        latch.enabled.store(true, Ordering::SeqCst);
        self.state
            .latches
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(latch.channel.id(), latch.clone());
    }
}

impl Drop for Live {
    /// Stops the server (the SDK's server would otherwise run until the process exits) and waits
    /// for its tasks.
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().wait_blocking();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wakeup_ends_a_wait_when_the_condition_changes_or_times_out() {
        let w = Wakeup::new();
        let flag = Arc::new(AtomicBool::new(false));
        let (w2, f2) = (w.clone(), flag.clone());
        let t = std::thread::spawn(move || {
            f2.store(true, Ordering::SeqCst);
            w2.notify();
        });
        assert!(w.wait_while(None, || !flag.load(Ordering::SeqCst)));
        t.join().unwrap();
        assert!(!w.wait_while(Some(Duration::from_millis(1)), || true));
    }

    #[test]
    fn a_latch_keeps_the_newest_entity_per_id() {
        use foxglove::messages::SceneEntityDeletion;
        use foxglove::messages::scene_entity_deletion::Type;
        let ctx = Context::new();
        let ch = Arc::new(ctx.channel_builder("/t").build::<SceneUpdate>());
        let l = Latch::new(ch);
        l.enabled.store(true, Ordering::SeqCst);
        let e = |id: &str, frame: &str| SceneEntity {
            id: id.into(),
            frame_id: frame.into(),
            ..Default::default()
        };
        l.apply(5, &SceneUpdate { deletions: vec![], entities: vec![e("a", "1"), e("b", "1")] });
        l.apply(3, &SceneUpdate { deletions: vec![], entities: vec![e("a", "2")] });
        let del =
            SceneEntityDeletion { r#type: Type::MatchingId as i32, id: "b".into(), ..Default::default() };
        l.apply(7, &SceneUpdate { deletions: vec![del], entities: vec![] });
        let st = l.state.lock().unwrap();
        assert_eq!(st.0, 7);
        assert_eq!(st.1.keys().collect::<Vec<_>>(), ["a"]);
        assert_eq!(st.1["a"].frame_id, "2");
    }
}
