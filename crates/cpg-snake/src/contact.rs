//! The wall-contact test: whether any link's footprint, grown by the contact margin, meets a
//! wall.

use crate::geometry::{Point, Segment};
use crate::params::SnakeParams;
use crate::world::World;

/// How far (m) beyond the links' reach a wall's bounding box must be for the contact test to
/// skip the wall unexamined: a micrometre, far above the rounding of the exact tests at the
/// course's scale (about 1e-14 m), so that skipping changes no result.
const BOX_MARGIN: f64 = 1e-6;

impl World {
    /// Whether a link of this world touches one of `walls`: its rectangle of half extents
    /// `link_length / 2 + contact_margin` by `link_width / 2 + contact_margin` meets a segment.
    pub(crate) fn touches_walls(&self, params: &SnakeParams, walls: &[Segment]) -> bool {
        self.first_contact(params, walls).is_some()
    }

    /// The first (link, wall) pair, walls in order and links head first within a wall, for
    /// which [`World::touches_walls`] holds.
    pub(crate) fn first_contact(
        &self,
        params: &SnakeParams,
        walls: &[Segment],
    ) -> Option<(usize, usize)> {
        let hl = 0.5 * params.link_length + params.contact_margin;
        let hw = 0.5 * params.link_width + params.contact_margin;
        let reach2 = hl * hl + hw * hw;
        let reach = reach2.sqrt();
        // The bounding box of all link centres, grown by a link's reach: only walls that meet
        // it can touch a link.
        let (mut lo, mut hi) = (
            Point::new(f64::INFINITY, f64::INFINITY),
            Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for state in &self.states {
            let c = state.centre();
            lo = Point::new(lo.x.min(c.x), lo.y.min(c.y));
            hi = Point::new(hi.x.max(c.x), hi.y.max(c.y));
        }
        let box_centre = (lo + hi) * 0.5;
        let half = (hi - lo) * 0.5;
        let x_axis = Point::new(1.0, 0.0);
        // A wall whose bounding box is clear of that box, by a margin far above rounding, is
        // clear of every link: skip it before the exact box test.
        let clear = Point::new(reach + BOX_MARGIN, reach + BOX_MARGIN);
        let (box_lo, box_hi) = (lo - clear, hi + clear);
        for (wall, w) in walls.iter().enumerate() {
            if w.misses_box(box_lo, box_hi) {
                continue;
            }
            if !w.meets_rectangle(box_centre, x_axis, half.x + reach, half.y + reach) {
                continue;
            }
            for (link, state) in self.states.iter().enumerate() {
                let c = state.centre();
                // Cheap rejection by the link's bounding circle first.
                if (w.closest_point(c) - c).norm_squared() > reach2 {
                    continue;
                }
                if w.meets_rectangle(c, state.axis(), hl, hw) {
                    return Some((link, wall));
                }
            }
        }
        None
    }
}
