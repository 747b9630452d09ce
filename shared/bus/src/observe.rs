//! Watching a run from outside it (`strapnav echo`, `strapnav topics`): open a topic only if
//! it exists (never create it), with whatever settings its creator gave it, and read what its
//! service says of itself.

use super::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;

/// A subscriber of an existing topic, with the topic's own description.
pub struct Observed<M: Message> {
    pub sub: Sub<M>,
    factory: PortFactory<ipc::Service, M, ()>,
}

/// What a topic's service says of itself.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub type_name: String,
    /// Publishers and subscribers attached now (an observer's own subscriber left out).
    pub publishers: usize,
    pub subscribers: usize,
    pub max_subscribers: usize,
    pub history: usize,
    pub buffer: usize,
    /// A full queue drops its oldest message (otherwise it holds the publisher back).
    pub safe_overflow: bool,
}

impl<M: Message> Observed<M> {
    pub fn info(&self) -> TopicInfo {
        let s = self.factory.static_config();
        let d = self.factory.dynamic_config();
        TopicInfo {
            type_name: s.message_type_details().payload.type_name().to_string(),
            publishers: d.number_of_publishers(),
            subscribers: d.number_of_subscribers().saturating_sub(1),
            max_subscribers: s.max_subscribers(),
            history: s.history_size(),
            buffer: s.subscriber_max_buffer_size(),
            safe_overflow: s.has_safe_overflow(),
        }
    }
}

impl Bus {
    /// Subscribe to `M`'s topic if it exists (`None` while it does not: the run's processes
    /// have not created it yet). Never creates a service.
    pub fn observe<M: Message>(&self) -> Result<Option<Observed<M>>, BusError> {
        let name: ServiceName =
            M::TOPIC.try_into().map_err(|e| topic_err(M::TOPIC, "name the service")(format!("{e:?}")))?;
        let factory = match self.node.service_builder(&name).publish_subscribe::<M>().open() {
            Ok(p) => p,
            Err(PublishSubscribeOpenError::DoesNotExist) => return Ok(None),
            Err(PublishSubscribeOpenError::ExceedsMaxNumberOfNodes) => {
                return Err(BusError::Full { topic: M::TOPIC, what: "node", max: self.data_topic_nodes() });
            }
            Err(e) => return Err(topic_err(M::TOPIC, "open the publish-subscribe service")(format!("{e:?}"))),
        };
        let event = match self.node.service_builder(&name).event().open() {
            Ok(e) => e,
            Err(EventOpenError::DoesNotExist) => return Ok(None),
            Err(EventOpenError::ExceedsMaxNumberOfNodes) => {
                return Err(BusError::Full { topic: M::TOPIC, what: "node", max: self.data_topic_nodes() });
            }
            Err(e) => return Err(topic_err(M::TOPIC, "open the event service")(format!("{e:?}"))),
        };
        // whatever buffer the creator allowed, up to ours
        let buffer = BUFFER.min(factory.static_config().subscriber_max_buffer_size());
        let sub = self.subscribe_to(&factory, &event, buffer)?;
        Ok(Some(Observed { sub, factory }))
    }
}
