//! Connectivity of a body eaten by a plane recession front: which pieces lose every structural
//! connection to the anchored part, and when.
//!
//! The body is a graph: elements (particles, or beam segments) and links between them (bonds,
//! the joints of a segment chain, load-carrying contacts). Depth d is the coordinate along the
//! front's normal n̂ (into the body). A front at depth f has removed every element with d ≤ f
//! (a particle whose centre it passed, a segment whose both nodes it passed) and every link with
//! depth ≤ f (a bond or joint whose shared point it passed, a contact whose zone it passed).
//! An element is *connected* at f when a path of remaining elements and links joins it to an
//! anchored element.
//!
//! While the front only removes (the body does not move), connectivity only ever breaks, and an
//! element e is connected at f exactly when f < c_e, its *connection depth*: the largest, over the
//! paths from e to an anchored element, of the smallest depth of an element or link on the path
//! (a maximum-bottleneck path). All connection depths come from one pass that adds links in
//! decreasing depth order to a union–find (Kruskal's maximum spanning forest; Tarjan, *Data
//! Structures and Network Algorithms*, 1983, ch. 2 and 6): when a link joins a component to the
//! anchored one at depth w, each member of that component gets c = w. This is the standard
//! offline form of deletion-only connectivity (deletions replayed backwards as insertions), so
//! the cost is one sort, O(L log L), plus O((N + L) α(N)) — never a search per front position.

use std::cmp::Ordering;

/// A structural link between two elements, lost when the front passes `depth` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    pub a: usize,
    pub b: usize,
    pub depth: f64,
}

/// The body's graph: removal depth of each element, anchored elements, links.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Body {
    /// Depth (m) at which the front removes element e.
    pub depth: Vec<f64>,
    /// Depth (m) at which the front first takes material from element e (≤ `depth`: a segment
    /// is cut from its first node on; a particle goes whole).
    pub reached: Vec<f64>,
    /// Elements held by the anchor (within the anchor depth of the back face).
    pub anchored: Vec<bool>,
    pub links: Vec<Link>,
}

/// Union–find with path halving and union by size, each set's members kept as a linked list
/// (`next`, with the list's last member `tail` at the root) so that a set joining the anchored
/// one can be walked once.
struct Sets {
    parent: Vec<usize>,
    size: Vec<usize>,
    next: Vec<usize>,
    tail: Vec<usize>,
}

const END: usize = usize::MAX;

impl Sets {
    fn new(n: usize) -> Sets {
        Sets {
            parent: (0..n).collect(),
            size: vec![1; n],
            next: vec![END; n],
            tail: (0..n).collect(),
        }
    }

    fn root(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    /// Joins the sets of roots `a` and `b` (distinct): the larger root stays, and its member
    /// list (which starts at the root) is followed by the other's.
    fn join(&mut self, a: usize, b: usize) {
        let (big, small) = if self.size[a] >= self.size[b] {
            (a, b)
        } else {
            (b, a)
        };
        self.parent[small] = big;
        self.size[big] += self.size[small];
        let big_tail = self.tail[big];
        self.next[big_tail] = small;
        self.tail[big] = self.tail[small];
    }

    /// The members of the set of root `root` (its list starts at the root).
    fn members(&self, root: usize) -> impl Iterator<Item = usize> + '_ {
        std::iter::successors(Some(root), |&m| Some(self.next[m]).filter(|&n| n != END))
    }
}

/// Connection depth c_e of every element (module doc): the front at f < c_e leaves e joined to
/// the anchor. An element with no path to the anchor even in the whole body belongs to a piece
/// held by nothing the model knows (a loose fiber): that piece stays in place until the front
/// first reaches it and then leaves whole, so its members get c = the smallest `reached` depth
/// in the piece.
pub fn connection_depths(body: &Body) -> Vec<f64> {
    let n = body.depth.len();
    // Element n is the anchor; element e is linked to it at its own removal depth.
    let anchor = n;
    let mut links: Vec<Link> = body
        .links
        .iter()
        .map(|l| Link {
            depth: l.depth.min(body.depth[l.a]).min(body.depth[l.b]),
            ..*l
        })
        .chain((0..n).filter(|&e| body.anchored[e]).map(|e| Link {
            a: e,
            b: anchor,
            depth: body.depth[e],
        }))
        .collect();
    links.sort_by(|p, q| q.depth.partial_cmp(&p.depth).unwrap_or(Ordering::Equal));
    let mut sets = Sets::new(n + 1);
    let mut depth = vec![f64::NEG_INFINITY; n];
    for l in links {
        let (ra, rb) = (sets.root(l.a), sets.root(l.b));
        if ra == rb {
            continue;
        }
        let anchored = sets.root(anchor);
        if ra == anchored || rb == anchored {
            let joining = if ra == anchored { rb } else { ra };
            for m in sets.members(joining) {
                depth[m] = l.depth;
            }
        }
        sets.join(ra, rb);
    }
    // The pieces never joined to the anchor leave when the front first reaches them.
    let loose: Vec<usize> = (0..n).filter(|&e| depth[e] == f64::NEG_INFINITY).collect();
    let mut first_reached = vec![f64::INFINITY; n + 1];
    for &e in &loose {
        let r = sets.root(e);
        first_reached[r] = first_reached[r].min(body.reached[e]);
    }
    for &e in &loose {
        depth[e] = first_reached[sets.root(e)];
    }
    depth
}

/// What the front does to each element over a sequence of front depths f_0 ≤ f_1 ≤ …: the step
/// at which it is removed by the front, or ejected (disconnected while the front has not reached
/// it; ejection is checked after the front's removal in the same step).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    Stays,
    Receded(usize),
    Ejected(usize),
}

/// The fate of each element for the front depths `fronts` (non-decreasing), from its removal
/// depth and connection depth.
pub fn fates(body: &Body, connection: &[f64], fronts: &[f64]) -> Vec<Fate> {
    let first_at = |d: f64| fronts.partition_point(|&f| f < d);
    (0..body.depth.len())
        .map(|e| {
            let removed = first_at(body.depth[e]);
            let cut_off = first_at(connection[e]);
            if cut_off < removed {
                Fate::Ejected(cut_off)
            } else if removed < fronts.len() {
                Fate::Receded(removed)
            } else {
                Fate::Stays
            }
        })
        .collect()
}

/// Number of pieces ejected at each step: the elements ejected in one step grouped by the links
/// between them that the front has not passed.
pub fn pieces_per_step(body: &Body, fates: &[Fate], fronts: &[f64]) -> Vec<usize> {
    let mut sets = Sets::new(body.depth.len());
    for l in &body.links {
        if let (Fate::Ejected(i), Fate::Ejected(j)) = (fates[l.a], fates[l.b]) {
            if i == j && l.depth > fronts[i] {
                let (ra, rb) = (sets.root(l.a), sets.root(l.b));
                if ra != rb {
                    sets.join(ra, rb);
                }
            }
        }
    }
    let mut pieces = vec![0; fronts.len()];
    for (e, fate) in fates.iter().enumerate() {
        if let Fate::Ejected(k) = fate {
            if sets.root(e) == e {
                pieces[*k] += 1;
            }
        }
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Brute force: at each front depth, a search from the anchored elements over what is left;
    /// a piece with no path to the anchor in the whole body leaves once the front reaches it.
    fn fates_by_search(body: &Body, fronts: &[f64]) -> Vec<Fate> {
        let n = body.depth.len();
        let neighbours = |e: usize, f: f64| {
            body.links.iter().filter_map(move |l| {
                let other = if l.a == e {
                    l.b
                } else if l.b == e {
                    l.a
                } else {
                    return None;
                };
                (l.depth > f).then_some(other)
            })
        };
        let search = |starts: Vec<usize>, f: f64, alive: &dyn Fn(usize) -> bool| {
            let mut reached = vec![false; n];
            let mut stack = starts;
            for &e in &stack {
                reached[e] = true;
            }
            while let Some(e) = stack.pop() {
                for o in neighbours(e, f) {
                    if alive(o) && !reached[o] {
                        reached[o] = true;
                        stack.push(o);
                    }
                }
            }
            reached
        };
        let held = search(
            (0..n).filter(|&e| body.anchored[e]).collect(),
            f64::NEG_INFINITY,
            &|_| true,
        );
        let mut fate = vec![Fate::Stays; n];
        for (k, &f) in fronts.iter().enumerate() {
            for e in 0..n {
                if fate[e] == Fate::Stays && body.depth[e] <= f {
                    fate[e] = Fate::Receded(k);
                }
            }
            let snapshot = fate.clone();
            let alive = |e: usize| snapshot[e] == Fate::Stays;
            let reached = search(
                (0..n).filter(|&e| body.anchored[e] && alive(e)).collect(),
                f,
                &alive,
            );
            for e in (0..n).filter(|&e| alive(e)) {
                let lost = if held[e] {
                    !reached[e]
                } else {
                    // The front has reached the loose piece of e (all links).
                    let piece = search(vec![e], f64::NEG_INFINITY, &|_| true);
                    (0..n).any(|m| piece[m] && body.reached[m] <= f)
                };
                if lost {
                    fate[e] = Fate::Ejected(k);
                }
            }
        }
        fate
    }

    fn random_body(rng: &mut rand::rngs::StdRng, n: usize, links: usize) -> Body {
        let depth: Vec<f64> = (0..n).map(|_| rng.gen_range(0.0..1.0)).collect();
        let reached = depth.iter().map(|&d| d - rng.gen_range(0.0..0.1)).collect();
        let anchored = depth.iter().map(|&d| d > 0.85).collect();
        let links = (0..links)
            .map(|_| {
                let (a, b) = (rng.gen_range(0..n), rng.gen_range(0..n));
                Link {
                    a,
                    b,
                    depth: rng.gen_range(0.0..1.2),
                }
            })
            .filter(|l| l.a != l.b)
            .collect();
        Body {
            depth,
            reached,
            anchored,
            links,
        }
    }

    #[test]
    fn fates_match_a_search_at_every_front_position() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let fronts: Vec<f64> = (0..=20).map(|k| k as f64 * 0.05).collect();
        for trial in 0..200 {
            let body = random_body(&mut rng, 40, 20 + trial % 60);
            let fast = fates(&body, &connection_depths(&body), &fronts);
            assert_eq!(fast, fates_by_search(&body, &fronts), "trial {trial}");
        }
    }

    #[test]
    fn pieces_count_the_ejected_components() {
        // Two chains 0-1-2 and 3-4 hanging from anchored element 5 by links at depth 0.3; the
        // front at 0.3 cuts both: two pieces, one step.
        let link = |a, b, depth| Link { a, b, depth };
        let body = Body {
            depth: vec![0.5, 0.5, 0.5, 0.5, 0.5, 1.0],
            reached: vec![0.5, 0.5, 0.5, 0.5, 0.5, 1.0],
            anchored: vec![false, false, false, false, false, true],
            links: vec![
                link(0, 1, 1.0),
                link(1, 2, 1.0),
                link(3, 4, 1.0),
                link(2, 5, 0.3),
                link(4, 5, 0.3),
            ],
        };
        let fronts = [0.0, 0.2, 0.3, 0.6];
        let c = connection_depths(&body);
        assert_eq!(c[..5], [0.3; 5]);
        let fate = fates(&body, &c, &fronts);
        assert!(fate[..5].iter().all(|f| *f == Fate::Ejected(2)));
        assert_eq!(fate[5], Fate::Stays);
        assert_eq!(pieces_per_step(&body, &fate, &fronts), [0, 0, 2, 0]);
    }
}
