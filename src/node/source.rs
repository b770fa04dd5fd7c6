//! Which publisher the node follows. Two publishers on one `/joint_states` (two drivers, a
//! bag played over a live robot) interleave two streams; differentiating across them gives
//! accelerations of 10⁵ rad/s² and torques to match. The node follows one publisher at a time,
//! by its GID, and refuses the others' samples until the followed one has been silent for
//! [`SILENCE`] (a publisher that died and came back has a new GID).

use std::time::{Duration, Instant};

/// How long the followed publisher must have been silent before another one is followed.
pub(crate) const SILENCE: Duration = Duration::from_millis(500);

/// What a sample from one publisher comes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Admit {
    /// From the publisher being followed (or the first one).
    Followed,
    /// From another publisher, now followed: the followed one was silent (a new stream).
    Switched,
    /// From another publisher while the followed one is alive: refused.
    Other,
}

/// The publisher being followed and when it was last heard from.
#[derive(Clone, Debug, Default)]
pub(crate) struct Source<Id> {
    followed: Option<(Id, Instant)>,
}

impl<Id: PartialEq + Copy> Source<Id> {
    pub(crate) fn admit(&mut self, id: Id, now: Instant) -> Admit {
        match &mut self.followed {
            None => {
                self.followed = Some((id, now));
                Admit::Followed
            }
            Some((f, seen)) if *f == id => {
                *seen = now;
                Admit::Followed
            }
            Some((_, seen)) if now.saturating_duration_since(*seen) > SILENCE => {
                self.followed = Some((id, now));
                Admit::Switched
            }
            Some(_) => Admit::Other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_one_publisher_until_it_falls_silent() {
        let t0 = Instant::now();
        let ms = |k: u64| t0 + Duration::from_millis(k);
        let mut s = Source::default();
        assert_eq!(s.admit(1, ms(0)), Admit::Followed);
        assert_eq!(s.admit(2, ms(1)), Admit::Other);
        assert_eq!(s.admit(1, ms(2)), Admit::Followed);
        // Publisher 1 is silent from 2 ms on: 2 is refused within SILENCE of that, then followed.
        assert_eq!(s.admit(2, ms(400)), Admit::Other);
        assert_eq!(s.admit(2, ms(503)), Admit::Switched);
        assert_eq!(s.admit(2, ms(504)), Admit::Followed);
        assert_eq!(s.admit(1, ms(505)), Admit::Other);
    }
}
