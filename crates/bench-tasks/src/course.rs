//! The crank course of figure 3: walls, entry, exit and centre line.

use cpg_snake::{Point, Segment};

/// The crank course read off the paper's figure 3 (`docs/reconstruction.md`), in metres.
///
/// - Left wall: (-1,-3) (-1,2) (1,4) (4,4) (5,5) (5,8).
/// - Right wall: (1,-3) (1,1) (2,2) (5,2) (7,4) (7,8).
/// - Back wall: (-1,-3) to (1,-3), closing the entry 1 m below the paper's y = -2, just below
///   the tail of a robot at a start pose (the tail reaches y = -2.7). Turning round and leaving
///   through the entry is therefore running into a wall, like any other wall contact.
/// - Exit: the open line y = 8 between x = 5 and x = 7; the course is passed when the head's
///   centre crosses it.
///
/// The centre line runs (0,-3) (0,1.5) (1.5,3) (4.5,3) (6,4.5) (6,8): the middle of each
/// straight and of each diagonal (whose walls are 3/sqrt 2 = 2.12 m apart). From the paper's
/// entry y = -2 it is 14.24 m long, from the start point (0,-1.37) 13.61 m: the paper's
/// "total length 13.7 m".
#[derive(Debug, Clone, PartialEq)]
pub struct CrankCourse {
    walls: Vec<Segment>,
    centre_line: Vec<Point>,
    cumulative: Vec<f64>,
}

/// The y coordinate of the exit line.
pub const EXIT_Y: f64 = 8.0;
/// The x range of the exit.
pub const EXIT_X: (f64, f64) = (5.0, 7.0);
/// The y coordinate of the back wall that closes the entry.
pub const BACK_WALL_Y: f64 = -3.0;
/// The paper's entry line y = -2, where progress 0 is counted from.
pub const ENTRY_Y: f64 = -2.0;

impl Default for CrankCourse {
    fn default() -> Self {
        Self::new()
    }
}

impl CrankCourse {
    /// The course of figure 3.
    pub fn new() -> Self {
        let left = [
            (-1.0, BACK_WALL_Y),
            (-1.0, 2.0),
            (1.0, 4.0),
            (4.0, 4.0),
            (5.0, 5.0),
            (5.0, 8.0),
        ];
        let right = [
            (1.0, BACK_WALL_Y),
            (1.0, 1.0),
            (2.0, 2.0),
            (5.0, 2.0),
            (7.0, 4.0),
            (7.0, 8.0),
        ];
        let mut walls = Vec::new();
        for chain in [&left, &right] {
            for w in chain.windows(2) {
                walls.push(Segment::new(w[0].0, w[0].1, w[1].0, w[1].1));
            }
        }
        walls.push(Segment::new(-1.0, BACK_WALL_Y, 1.0, BACK_WALL_Y));
        let centre_line = vec![
            Point::new(0.0, ENTRY_Y),
            Point::new(0.0, 1.5),
            Point::new(1.5, 3.0),
            Point::new(4.5, 3.0),
            Point::new(6.0, 4.5),
            Point::new(6.0, EXIT_Y),
        ];
        let mut cumulative = vec![0.0];
        for w in centre_line.windows(2) {
            let last = *cumulative.last().unwrap_or(&0.0);
            cumulative.push(last + (w[1] - w[0]).norm());
        }
        Self {
            walls,
            centre_line,
            cumulative,
        }
    }

    /// The wall segments handed to the simulator (left wall, right wall, back wall).
    pub fn walls(&self) -> &[Segment] {
        &self.walls
    }

    /// The centre line's vertices, from the entry (0, -2) to the exit (6, 8).
    pub fn centre_line(&self) -> &[Point] {
        &self.centre_line
    }

    /// Length of the centre line from the entry to the exit (14.24 m).
    pub fn length(&self) -> f64 {
        *self.cumulative.last().unwrap_or(&0.0)
    }

    /// Progress of point `p` along the course: the arc length, from the entry, of the centre
    /// line's point nearest to `p` (negative below the entry line, on the centre line's
    /// downward continuation).
    pub fn progress(&self, p: Point) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for (k, w) in self.centre_line.windows(2).enumerate() {
            let seg = Segment { a: w[0], b: w[1] };
            let q = seg.closest_point(p);
            let dist = (q - p).norm();
            if dist < best.0 {
                best = (dist, self.cumulative[k] + (q - w[0]).norm());
            }
        }
        // Below the entry the first piece continues downwards.
        if p.y < ENTRY_Y && p.x.abs() <= 1.0 {
            return p.y - ENTRY_Y;
        }
        best.1
    }

    /// Whether the segment from `before` to `after` (two head positions) crosses the exit line
    /// upwards, within the exit's x range.
    pub fn crosses_exit(&self, before: Point, after: Point) -> bool {
        if !(before.y < EXIT_Y && after.y >= EXIT_Y) {
            return false;
        }
        let t = (EXIT_Y - before.y) / (after.y - before.y);
        let x = before.x + t * (after.x - before.x);
        (EXIT_X.0..=EXIT_X.1).contains(&x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_line_length_matches_the_paper() {
        let c = CrankCourse::new();
        // 3.5 + 1.5 sqrt 2 + 3 + 1.5 sqrt 2 + 3.5, by hand.
        let expected = 10.0 + 3.0 * 2f64.sqrt();
        assert!((c.length() - expected).abs() < 1e-12);
        // From the start point (0, -1.37): 13.61 m, the paper's 13.7 m within 0.1 m.
        let from_start = c.length() - c.progress(Point::new(0.0, -1.37));
        assert!((from_start - 13.7).abs() < 0.1, "{from_start}");
    }

    #[test]
    fn progress_at_known_points() {
        let c = CrankCourse::new();
        assert!((c.progress(Point::new(0.3, 0.0)) - 2.0).abs() < 1e-12);
        // Middle of the horizontal corridor: 3.5 + 1.5 sqrt 2 + 1.5.
        let mid = 5.0 + 1.5 * 2f64.sqrt();
        assert!((c.progress(Point::new(3.0, 3.4)) - mid).abs() < 1e-12);
        assert!((c.progress(Point::new(6.0, 8.0)) - c.length()).abs() < 1e-12);
        assert!((c.progress(Point::new(0.0, -2.5)) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn exit_crossing() {
        let c = CrankCourse::new();
        assert!(c.crosses_exit(Point::new(6.0, 7.99), Point::new(6.0, 8.01)));
        assert!(!c.crosses_exit(Point::new(6.0, 8.01), Point::new(6.0, 8.02)));
        assert!(!c.crosses_exit(Point::new(6.0, 7.9), Point::new(6.0, 7.99)));
        assert!(!c.crosses_exit(Point::new(4.0, 7.99), Point::new(4.0, 8.01)));
        assert!(!c.crosses_exit(Point::new(6.0, 8.01), Point::new(6.0, 7.99)));
    }

    #[test]
    fn walls_are_closed_except_the_exit() {
        let c = CrankCourse::new();
        assert_eq!(c.walls().len(), 11);
        // Both chains end on the exit line, at x = 5 and x = 7.
        let tops: Vec<_> = c
            .walls()
            .iter()
            .filter(|w| w.b.y == EXIT_Y)
            .map(|w| w.b.x)
            .collect();
        assert_eq!(tops, vec![5.0, 7.0]);
    }
}
