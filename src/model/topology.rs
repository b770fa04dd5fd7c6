//! Numbering from the base (the paper's §2.1) and the FATHER array.
//!
//! Link 0 is the base (the URDF root). Every moving joint gets the next number in a depth-first
//! walk from the base that visits child joints in file order, and the link it moves shares its
//! number, so a father always comes before its children: `father[i] < i`. Links attached by
//! fixed joints are not numbered: they are folded rigidly into the moving link (or the base) they
//! hang from, keeping their inertia, exactly as Pinocchio and KDL do.

use super::urdf::{Description, JointType};

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Topology {
    /// The URDF root link (index into `Description::links`): link 0.
    pub(crate) root: usize,
    /// `father[i]` for link `i` in `1..=n`; `father[0] = 0` stands for the paper's "−1".
    pub(crate) father: Vec<usize>,
    /// `joint[i]`: the URDF joint (index into `Description::joints`) that moves link `i`;
    /// `joint[0]` is unused.
    pub(crate) joint: Vec<usize>,
    /// For every URDF link: the numbered link it belongs to and the fixed joints, from that
    /// link's own frame down to it, whose origins place it there.
    pub(crate) link_body: Vec<(usize, Vec<usize>)>,
    /// Number of (link, proper ancestor) pairs: D(q)'s structural nonzeros in one triangle
    /// off the diagonal.
    pub(crate) ancestor_pairs: usize,
}

impl Topology {
    pub(crate) fn new(d: &Description) -> Topology {
        let mut has_parent = vec![false; d.links.len()];
        // Each link's child joints, in file order.
        let mut children = vec![Vec::new(); d.links.len()];
        for (ji, j) in d.joints.iter().enumerate() {
            has_parent[j.child] = true;
            children[j.parent].push(ji);
        }
        let root = has_parent
            .iter()
            .position(|&p| !p)
            .expect("validated: one root");
        let mut t = Topology {
            root,
            father: vec![0],
            joint: vec![usize::MAX],
            link_body: vec![(0, Vec::new()); d.links.len()],
            ancestor_pairs: 0,
        };
        t.walk(d, &children, root);
        // Proper ancestors other than the base: one more than the father's, which has them too.
        let mut ancestors = vec![0usize; t.n() + 1];
        for i in 1..=t.n() {
            let f = t.father[i];
            ancestors[i] = if f == 0 { 0 } else { ancestors[f] + 1 };
        }
        t.ancestor_pairs = ancestors.iter().sum();
        t
    }

    /// Number of moving joints (= numbered links other than the base).
    pub(crate) fn n(&self) -> usize {
        self.father.len() - 1
    }

    /// Numbers the links below `root` depth first, children in file order (pre-order, so
    /// `father[i] < i`), with a stack of its own: a chain of links is as deep as it is long.
    fn walk(&mut self, d: &Description, children: &[Vec<usize>], root: usize) {
        // (link, the joint above it, the numbered link above, fixed joints down from it).
        let mut stack: Vec<(usize, Option<usize>, usize, Vec<usize>)> =
            vec![(root, None, 0, Vec::new())];
        while let Some((link, joint, above, mut chain)) = stack.pop() {
            let body = match joint {
                Some(ji) if d.joints[ji].kind != JointType::Fixed => {
                    let i = self.father.len();
                    self.father.push(above);
                    self.joint.push(ji);
                    chain.clear();
                    i
                }
                Some(ji) => {
                    chain.push(ji);
                    above
                }
                None => 0,
            };
            for &ji in children[link].iter().rev() {
                stack.push((d.joints[ji].child, Some(ji), body, chain.clone()));
            }
            self.link_body[link] = (body, chain);
        }
    }

    /// Is `a` on the path from link `b` to the base (or `b` itself)?
    pub(crate) fn supports(&self, a: usize, mut b: usize) -> bool {
        while b > a {
            b = self.father[b];
        }
        a == b
    }
}
