//! Pairs each pose's intent with the command of the same pose, whichever arrives first.
//!
//! The bridge publishes a pose's posterior to ROS with its command's α and its source
//! stamp, so it needs both. They come on two iceoryx2 inputs, and the runner drains one
//! input before the next: after a stall (a busy host, a slow DDS write) the bridge takes
//! every queued intent and then every queued command. Holding only the newest of each lost
//! every intent but the last of such a burst (the CI failure of stop 41: 12 of 1000 poses
//! answered without their intent). So both are kept by sequence number in a ring, and a
//! pair goes out once, when its second half arrives.
//!
//! Memory is bounded by [`PAIRING_SLOTS`]: a burst longer than that (at 200 Hz, a stall of
//! over a second, when the commands are long past the actuator's timeout anyway) overwrites
//! the oldest slots, and their intents go unpublished.

/// Poses whose halves are kept: at 1 kHz, 256 ms of commands behind their intents.
pub const PAIRING_SLOTS: usize = 256;

#[derive(Clone, Copy)]
struct Slot<I, C> {
    seq: u64,
    intent: Option<I>,
    command: Option<C>,
    published: bool,
}

/// The ring of halves, `I` the intent, `C` what the command contributes (α and stamp).
pub struct Pairing<I: Copy, C: Copy> {
    slots: Vec<Slot<I, C>>,
}

impl<I: Copy, C: Copy> Default for Pairing<I, C> {
    fn default() -> Self {
        Self {
            slots: vec![
                Slot {
                    seq: u64::MAX,
                    intent: None,
                    command: None,
                    published: false,
                };
                PAIRING_SLOTS
            ],
        }
    }
}

impl<I: Copy, C: Copy> Pairing<I, C> {
    /// The slot of `seq`, emptied first when it held an older pose.
    fn slot(&mut self, seq: u64) -> &mut Slot<I, C> {
        let s = &mut self.slots[(seq % PAIRING_SLOTS as u64) as usize];
        if s.seq != seq {
            *s = Slot {
                seq,
                intent: None,
                command: None,
                published: false,
            };
        }
        s
    }

    /// Keeps `seq`'s intent; the pair when its command was already here (to publish now).
    pub fn intent(&mut self, seq: u64, intent: I) -> Option<(I, C)> {
        let s = self.slot(seq);
        s.intent = Some(intent);
        Self::ready(s)
    }

    /// Keeps `seq`'s command; the pair when its intent was already here (to publish now).
    pub fn command(&mut self, seq: u64, command: C) -> Option<(I, C)> {
        let s = self.slot(seq);
        s.command = Some(command);
        Self::ready(s)
    }

    /// The intent of `seq` if it has arrived (for the markers of that pose).
    pub fn intent_of(&self, seq: u64) -> Option<&I> {
        let s = &self.slots[(seq % PAIRING_SLOTS as u64) as usize];
        s.intent.as_ref().filter(|_| s.seq == seq)
    }

    fn ready(s: &mut Slot<I, C>) -> Option<(I, C)> {
        if s.published {
            return None;
        }
        let pair = s.intent.zip(s.command)?;
        s.published = true;
        Some(pair)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_of_intents_before_their_commands_pairs_every_one() {
        let mut p: Pairing<u64, f64> = Pairing::default();
        for seq in 1..=20 {
            assert_eq!(p.intent(seq, seq * 10), None);
        }
        for seq in 1..=20 {
            assert_eq!(p.command(seq, seq as f64), Some((seq * 10, seq as f64)));
        }
    }

    #[test]
    fn a_command_first_pairs_when_its_intent_comes_and_each_pair_goes_out_once() {
        let mut p: Pairing<u64, f64> = Pairing::default();
        assert_eq!(p.command(7, 0.5), None);
        assert_eq!(p.intent_of(7), None);
        assert_eq!(p.intent(7, 70), Some((70, 0.5)));
        assert_eq!(p.intent_of(7), Some(&70));
        assert_eq!(p.intent(7, 70), None, "a repeat is not published twice");
        assert_eq!(p.command(7, 0.5), None);
    }

    #[test]
    fn a_pose_that_reuses_a_slot_does_not_pair_with_the_old_halves() {
        let mut p: Pairing<u64, f64> = Pairing::default();
        assert_eq!(p.intent(3, 30), None);
        let later = 3 + PAIRING_SLOTS as u64;
        assert_eq!(
            p.command(later, 1.0),
            None,
            "pose 3's intent is not pose {later}'s"
        );
        assert_eq!(p.intent_of(3), None);
        // A pose without an intent (infer skipped it) never pairs.
        assert_eq!(p.command(4, 1.0), None);
        assert_eq!(p.intent(later, 31), Some((31, 1.0)));
    }
}
