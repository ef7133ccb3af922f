//! One DB variable (`CMOOSDBVar`) and one subscription to it (`CMOOSRegisterInfo`), PROTOCOL.md §7.

use std::collections::{BTreeMap, BTreeSet};

use bytes::Bytes;

use super::Mail;
use crate::wire::{DataType, Message, MessageView, MsgType};

/// A client's subscription to one variable.
#[derive(Debug, Clone, PartialEq)]
pub struct RegisterInfo {
    /// Minimum seconds between forwarded writes; 0 forwards every write.
    pub interval: f64,
    /// DB time of the last write forwarded to this client.
    pub last_sent: f64,
    /// The subscriber's slot in the DB's client table (where its mailbox is).
    pub slot: usize,
}

impl RegisterInfo {
    pub fn new(interval: f64, slot: usize) -> Self {
        RegisterInfo {
            interval,
            last_sent: f64::NEG_INFINITY,
            slot,
        }
    }

    /// `CMOOSRegisterInfo::Expired`: the writes in between are dropped, not coalesced.
    pub fn expired(&self, now: f64) -> bool {
        self.interval <= 0.0 || now - self.last_sent >= self.interval
    }
}

/// A variable as the DB stores it.
#[derive(Debug, Clone)]
pub struct Var {
    pub name: Bytes,
    /// Fixed by the first write; `~` while only registered.
    pub data_type: DataType,
    /// The last write's value if the variable is a double; -1, or what the DB set for a
    /// built-in, otherwise.
    pub dval: f64,
    /// The time field of the last accepted write.
    pub time: f64,
    /// The last accepted write, the very mail the DB forwarded (community filled): where the
    /// writer, source aux, community and payload are kept, so that storing a write costs one
    /// count instead of a copy of each field. For a built-in not yet written, the DB's own
    /// writer and community.
    last: Option<Mail>,
    /// Accepted writes; 0 for a placeholder or a register-before-write.
    pub written_to: u64,
    /// DB time of the last accepted write.
    pub written_time: f64,
    /// Write frequency estimate in Hz (DB_VARSUMMARY, ALL's dval2).
    pub write_freq: f64,
    stats_time: f64,
    stats_writes: u64,
    /// Every source that ever wrote it (DB_RWSUMMARY, PROC_SUMMARY).
    pub writers: BTreeSet<Bytes>,
    /// Subscribers by client name.
    pub subscribers: BTreeMap<Bytes, RegisterInfo>,
}

impl Var {
    pub fn new(name: Bytes, data_type: DataType) -> Var {
        Var {
            name,
            data_type,
            dval: -1.0,
            time: -1.0,
            last: None,
            written_to: 0,
            written_time: -1.0,
            write_freq: 0.0,
            stats_time: f64::NEG_INFINITY,
            stats_writes: 0,
            writers: BTreeSet::new(),
            subscribers: BTreeMap::new(),
        }
    }

    /// Last writer (`m_sWhoChangedMe`); empty until written.
    pub fn writer(&self) -> &[u8] {
        self.last.as_ref().map_or(&[], |m| m.view().src)
    }

    /// The last writer's source aux field.
    pub fn src_aux(&self) -> &[u8] {
        self.last.as_ref().map_or(&[], |m| m.view().src_aux)
    }

    /// The community of the last write (the DB's own if the writer gave none).
    pub fn community(&self) -> &[u8] {
        self.last.as_ref().map_or(&[], |m| m.view().community)
    }

    /// The last write's string or binary payload; empty for a double.
    pub fn sval(&self) -> &[u8] {
        match (self.data_type, &self.last) {
            (DataType::STRING | DataType::BINARY, Some(m)) => m.view().sval,
            _ => &[],
        }
    }

    /// A built-in before its first write: the DB as its writer, in the DB's community.
    pub fn set_placeholder(&mut self, writer: Bytes, community: Bytes) {
        let mut m = Message::new(MsgType::NOTIFY, self.name.clone());
        m.src = writer;
        m.community = community;
        self.last = Some(Mail::new(&m));
    }

    /// Stores an accepted write, `mail` (type already checked; community filled), read as `v`,
    /// and updates the write frequency estimate.
    pub fn store(&mut self, mail: &Mail, v: &MessageView<'_>, now: f64) {
        debug_assert_eq!(mail.view().key, v.key);
        self.written_time = now;
        self.time = v.time;
        if self.data_type == DataType::DOUBLE {
            self.dval = v.dval;
        }
        if !self.writers.contains(v.src) {
            self.writers.insert(Bytes::copy_from_slice(v.src));
        }
        self.last = Some(mail.clone());
        self.written_to += 1;
        // An IIR estimate refreshed at most every 0.5 s; over 10 s of silence resets it.
        let dt = now - self.stats_time;
        if dt > 0.5 {
            if dt > 10.0 {
                self.write_freq = 0.0;
            } else {
                let writes = (self.written_to - self.stats_writes) as f64;
                self.write_freq = 0.5 * self.write_freq + 0.5 / (dt / writes);
            }
            self.stats_writes = self.written_to;
            self.stats_time = now;
        }
    }

    /// `Var2Msg`: the stored value as a NOTIFY with id -1 (what a new subscriber gets at once).
    pub fn to_msg(&self) -> Message {
        let mut m = Message::new(MsgType::NOTIFY, self.name.clone());
        m.time = self.time;
        m.data_type = self.data_type;
        m.src = Bytes::copy_from_slice(self.writer());
        m.src_aux = Bytes::copy_from_slice(self.src_aux());
        m.community = Bytes::copy_from_slice(self.community());
        match self.data_type {
            DataType::DOUBLE => m.dval = self.dval,
            DataType::STRING | DataType::BINARY => m.sval = Bytes::copy_from_slice(self.sval()),
            _ => {}
        }
        m
    }

    /// `DB_CLEAR`: back to never written (subscriptions stay).
    pub fn reset(&mut self) {
        let subscribers = std::mem::take(&mut self.subscribers);
        let data_type = self.data_type;
        *self = Var::new(self.name.clone(), data_type);
        self.subscribers = subscribers;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_zero_always_expires() {
        let mut r = RegisterInfo::new(0.0, 0);
        r.last_sent = 10.0;
        assert!(r.expired(10.0));
    }

    #[test]
    fn interval_expires_after_period() {
        let mut r = RegisterInfo::new(1.0, 0);
        assert!(r.expired(0.0));
        r.last_sent = 5.0;
        assert!(!r.expired(5.99));
        assert!(r.expired(6.0));
    }

    #[test]
    fn write_frequency_like_the_reference() {
        // DB_EVENT in vector 08: written at 0.1 s and 0.7 s -> "0.8 Hz"
        let mut v = Var::new(Bytes::from_static(b"E"), DataType::STRING);
        let m = Message::notify("E", "x", 0.0);
        let mail = Mail::new(&m);
        v.store(&mail, &m.view(), 100.1);
        assert_eq!(v.write_freq, 0.0);
        v.store(&mail, &m.view(), 100.7);
        assert_eq!(format!("{:.1}", v.write_freq), "0.8");
    }
}
