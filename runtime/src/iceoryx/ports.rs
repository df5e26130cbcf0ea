//! iceoryx2 ports of the pipeline: one node per service process, a publisher that notifies the
//! topic's event service after each send, and a subscriber with an optional listener to sleep on.
//!
//! Every process opens a topic with the same quality of service, so whoever comes first creates
//! it and the others' checks pass; a foreign process that opens with defaults is compatible.

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use ipc_types::{ServiceNames, Topic};

use crate::transport::{source, TransportError};

fn open_error<E: std::error::Error + Send + Sync + 'static>(
    what: &'static str,
    topic: &str,
) -> impl FnOnce(E) -> TransportError {
    let topic = topic.to_string();
    move |e| TransportError::Open {
        what,
        topic,
        source: source(e),
    }
}

pub use super::Ipc;

/// Most publishers per topic: the pipeline's own plus a foreign one (a second device, a test).
pub const MAX_PUBLISHERS: usize = 4;
/// Most subscribers per topic: the pipeline's own plus loggers, GUIs, tests.
pub const MAX_SUBSCRIBERS: usize = 16;

/// The node of one service process and the names of its pipeline.
pub struct Ports {
    node: Node<Ipc>,
    names: ServiceNames,
    queue_depth: usize,
    /// Topics already warned about (one bit per [`Topic`]), so polling code does not repeat it.
    warned: std::cell::Cell<u32>,
}

impl Ports {
    /// Creates the node `PREFIX/role` with iceoryx2's signal handling disabled (this process
    /// owns the signals, see [`crate::stop`]). It removes nothing: cleaning up what
    /// crashed runs left is [`super::cleanup::leftovers_of`], an explicit step of the
    /// transport's start, limited to this prefix.
    pub fn new(prefix: &str, role: &str, queue_depth: usize) -> Result<Self, TransportError> {
        super::cleanup::quiet();
        let names = ServiceNames::new(prefix)
            .map_err(|e| TransportError::Setup(format!("invalid pipeline prefix: {e}")))?;
        let node_name: NodeName =
            names
                .node(role)
                .as_str()
                .try_into()
                .map_err(|e| TransportError::Open {
                    what: "a node named",
                    topic: names.node(role),
                    source: source(e),
                })?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| TransportError::Open {
                what: "the iceoryx2 node",
                topic: node_name.to_string(),
                source: source(e),
            })?;
        Ok(Self {
            node,
            names,
            queue_depth,
            warned: std::cell::Cell::new(0),
        })
    }

    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    fn service_name(&self, topic: Topic) -> Result<ServiceName, TransportError> {
        let name = self.names.of(topic);
        name.as_str().try_into().map_err(|e| TransportError::Open {
            what: "a service named",
            topic: name.clone(),
            source: source(e),
        })
    }

    fn pubsub<T: Debug + ZeroCopySend>(
        &self,
        topic: Topic,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>,
        TransportError,
    > {
        use iceoryx2::service::builder::publish_subscribe::{
            PublishSubscribeOpenError as Open, PublishSubscribeOpenOrCreateError as OpenOrCreate,
        };
        let name = self.service_name(topic)?;
        let ours = self
            .node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .subscriber_max_buffer_size(self.queue_depth.max(1))
            .history_size(topic.history())
            .enable_safe_overflow(true)
            .open_or_create();
        match ours {
            Ok(service) => Ok(service),
            // Another process created the topic with smaller limits (a foreign peer on its
            // defaults, a tool with another queue depth): join it as it is rather than refuse
            // to run; its limits then apply, and what they cost shows as lost messages.
            Err(OpenOrCreate::PublishSubscribeOpenError(
                e @ (Open::DoesNotSupportRequestedMinBufferSize
                | Open::DoesNotSupportRequestedMinHistorySize
                | Open::DoesNotSupportRequestedAmountOfPublishers
                | Open::DoesNotSupportRequestedAmountOfSubscribers),
            )) => {
                self.warn_once(topic as u32, name.as_str(), &format!("{e:?}"));
                self.node
                    .service_builder(&name)
                    .publish_subscribe::<T>()
                    .open()
                    .map_err(open_error("the publish-subscribe service", name.as_str()))
            }
            Err(OpenOrCreate::PublishSubscribeOpenError(Open::IncompatibleTypes)) => {
                Err(TransportError::IncompatibleLayout {
                    topic: name.to_string(),
                    type_name: crate::message::type_name_of(topic),
                    size: std::mem::size_of::<T>(),
                    max_goals: ipc_types::MAX_GOALS,
                })
            }
            Err(e) => Err(open_error("the publish-subscribe service", name.as_str())(
                e,
            )),
        }
    }

    fn event(
        &self,
        topic: Topic,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, TransportError> {
        use iceoryx2::service::builder::event::{
            EventOpenError as Open, EventOpenOrCreateError as OpenOrCreate,
        };
        let name = self.service_name(topic)?;
        let ours = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(MAX_PUBLISHERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create();
        match ours {
            Ok(service) => Ok(service),
            // As for the topic itself (see `pubsub`).
            Err(OpenOrCreate::EventOpenError(
                e @ (Open::DoesNotSupportRequestedAmountOfNotifiers
                | Open::DoesNotSupportRequestedAmountOfListeners),
            )) => {
                self.warn_once(
                    topic as u32 + 16,
                    &format!("{name} (event)"),
                    &format!("{e:?}"),
                );
                self.node
                    .service_builder(&name)
                    .event()
                    .open()
                    .map_err(open_error("the event service", name.as_str()))
            }
            Err(e) => Err(open_error("the event service", name.as_str())(e)),
        }
    }

    /// `slot`: the topic's index, plus 16 for its event service.
    fn warn_once(&self, slot: u32, what: &str, why: &str) {
        let bit = 1u32 << slot;
        if self.warned.get() & bit == 0 {
            self.warned.set(self.warned.get() | bit);
            eprintln!(
                "warning: {what} was created by another process with smaller limits ({why}); joining it as it is"
            );
        }
    }

    /// A publisher on `topic` that wakes the topic's listeners after every send.
    pub fn publisher<T: Debug + ZeroCopySend + Copy>(
        &self,
        topic: Topic,
    ) -> Result<Out<T>, TransportError> {
        let service = self.pubsub::<T>(topic)?;
        let name = self.names.of(topic);
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(open_error("a publisher", &name))?;
        let notifier = self
            .event(topic)?
            .notifier_builder()
            .create()
            .map_err(open_error("a notifier", &name))?;
        Ok(Out {
            publisher,
            notifier,
            service,
            topic,
        })
    }

    /// A subscriber on `topic`, with a listener on its event service when the caller will
    /// sleep on it (event and hybrid waiting; a spinning reader needs none).
    pub fn subscriber<T: Debug + ZeroCopySend + Copy>(
        &self,
        topic: Topic,
        with_listener: bool,
    ) -> Result<In<T>, TransportError> {
        let service = self.pubsub::<T>(topic)?;
        let name = self.names.of(topic);
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(open_error("a subscriber", &name))?;
        let listener = if with_listener {
            Some(
                self.event(topic)?
                    .listener_builder()
                    .create()
                    .map_err(open_error("a listener", &name))?,
            )
        } else {
            None
        };
        Ok(In {
            subscriber,
            listener,
            topic,
        })
    }

    /// Number of subscribers currently connected to `topic` (to wait for downstream readers).
    pub fn subscribers_of<T: Debug + ZeroCopySend>(
        &self,
        topic: Topic,
    ) -> Result<usize, TransportError> {
        Ok(self
            .pubsub::<T>(topic)?
            .dynamic_config()
            .number_of_subscribers())
    }
}

/// A publisher plus the notifier of its topic's event service.
pub struct Out<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>,
    topic: Topic,
}

impl<T: Debug + ZeroCopySend + Copy> Out<T> {
    /// Writes `value` into a loaned shared-memory sample, sends it, wakes the listeners.
    /// Returns the number of subscribers reached.
    #[inline]
    pub fn send(&self, value: T) -> Result<usize, TransportError> {
        let err = |e| TransportError::Send {
            topic: self.topic.suffix().to_string(),
            source: e,
        };
        let sample = self.publisher.loan_uninit().map_err(|e| err(source(e)))?;
        let reached = sample
            .write_payload(value)
            .send()
            .map_err(|e| err(source(e)))?;
        self.notifier.notify().map_err(|e| err(source(e)))?;
        Ok(reached)
    }

    /// Connects subscribers that joined since the last send and hands them the history
    /// (iceoryx2 does this only on send, so a writer that sends rarely, like the goal set's,
    /// must call it regularly for late joiners to get the current value).
    pub fn update_connections(&self) -> Result<(), TransportError> {
        self.publisher
            .update_connections()
            .map_err(|e| TransportError::Send {
                topic: self.topic.suffix().to_string(),
                source: source(e),
            })
    }

    /// Subscribers currently connected.
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }
}

/// A subscriber plus, optionally, a listener to sleep on.
pub struct In<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Option<Listener<Ipc>>,
    topic: Topic,
}

impl<T: Debug + ZeroCopySend + Copy> In<T> {
    /// The next message, copied out of shared memory (the messages are small and the sample
    /// is released at once, so a slow stage never holds the publisher's memory).
    #[inline]
    pub fn receive(&self) -> Result<Option<T>, TransportError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(TransportError::Receive {
                topic: self.topic.suffix().to_string(),
                source: source(e),
            }),
        }
    }

    pub fn has_listener(&self) -> bool {
        self.listener.is_some()
    }

    /// Sleeps until the topic's publisher notifies or `timeout` passes; consumes the pending
    /// notifications. Without a listener it returns at once.
    pub fn wait_event(&self, timeout: Duration) -> Result<(), TransportError> {
        if let Some(l) = &self.listener {
            match l.timed_wait(|_| {}, timeout) {
                // A signal (our own SIGTERM) ends the wait; the caller checks its stop flag.
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => {
                    return Err(TransportError::Wait {
                        topic: self.topic.suffix().to_string(),
                        source: source(e),
                    })
                }
            }
        }
        Ok(())
    }

    /// Consumes pending notifications without blocking, so a reader that found its data by
    /// polling does not wake up for it again.
    #[inline]
    pub fn drain_events(&self) {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
    }
}

impl<T: Debug + ZeroCopySend + Copy> Out<T> {
    /// The topic this publisher serves.
    pub fn topic(&self) -> Topic {
        self.topic
    }
}
