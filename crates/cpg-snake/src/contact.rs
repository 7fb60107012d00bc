//! The wall-contact test: whether any link's footprint, grown by the contact margin, meets a
//! wall.

use crate::geometry::{Point, Segment};
use crate::params::SnakeParams;
use crate::world::World;

impl World {
    /// Whether a link of this world touches one of `walls`: its rectangle of half extents
    /// `link_length / 2 + contact_margin` by `link_width / 2 + contact_margin` meets a segment.
    pub(crate) fn touches_walls(&self, params: &SnakeParams, walls: &[Segment]) -> bool {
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
        for &h in &self.links {
            let c = self.centre(h);
            lo = Point::new(lo.x.min(c.x), lo.y.min(c.y));
            hi = Point::new(hi.x.max(c.x), hi.y.max(c.y));
        }
        let box_centre = (lo + hi) * 0.5;
        let half = (hi - lo) * 0.5;
        let x_axis = Point::new(1.0, 0.0);
        for w in walls {
            if !w.meets_rectangle(box_centre, x_axis, half.x + reach, half.y + reach) {
                continue;
            }
            for &h in &self.links {
                let c = self.centre(h);
                // Cheap rejection by the link's bounding circle first.
                if (w.closest_point(c) - c).norm_squared() > reach2 {
                    continue;
                }
                if w.meets_rectangle(c, self.axis(h), hl, hw) {
                    return true;
                }
            }
        }
        false
    }
}
