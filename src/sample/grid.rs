//! A uniform cell grid over the cylinder for the settled (frozen) grains.
//!
//! Cells are at least `2 R_max + skin` wide, so every grain that can touch a grain of radius
//! `≤ R_max` within the skin lies in the 3×3×3 block around it. With a radius ratio of 20
//! that block holds a few hundred grains; the falling grain keeps its own short neighbour
//! list and asks the grid only when it has moved half a skin, so the cost stays small.

/// Cell grid of grain indices, in the units of the positions given (here `R_min`).
#[derive(Debug, Clone)]
pub struct Grid {
    cell: f64,
    origin: [f64; 3],
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    /// A grid covering `[-half_width, half_width]² × [0, height]` with cells of at least
    /// `min_cell`.
    pub fn new(half_width: f64, height: f64, min_cell: f64) -> Self {
        let span = [2.0 * half_width, 2.0 * half_width, height];
        let dims = span.map(|s| ((s / min_cell).floor() as usize).max(1));
        // Cells are stretched to fill the box exactly but never shrunk below `min_cell`.
        let cell = (0..3)
            .map(|k| span[k] / dims[k] as f64)
            .fold(f64::INFINITY, f64::min);
        let dims = span.map(|s| ((s / cell).ceil() as usize).max(1));
        Grid {
            cell,
            origin: [-half_width, -half_width, 0.0],
            dims,
            cells: vec![Vec::new(); dims[0] * dims[1] * dims[2]],
        }
    }

    /// The number of cells [`Grid::new`] would allocate for the same box, as a float (it may
    /// exceed any machine: that is what it is asked for).
    pub fn cells_for(half_width: f64, height: f64, min_cell: f64) -> f64 {
        let span = [2.0 * half_width, 2.0 * half_width, height];
        let dims = span.map(|s| (s / min_cell).floor().max(1.0));
        let cell = (0..3)
            .map(|k| span[k] / dims[k])
            .fold(f64::INFINITY, f64::min);
        span.iter().map(|s| (s / cell).ceil().max(1.0)).product()
    }

    /// Cell width.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    fn coord(&self, p: [f64; 3], k: usize) -> usize {
        let c = ((p[k] - self.origin[k]) / self.cell).floor();
        (c.max(0.0) as usize).min(self.dims[k] - 1)
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Adds grain `id` at position `p`.
    pub fn insert(&mut self, id: u32, p: [f64; 3]) {
        let c = [self.coord(p, 0), self.coord(p, 1), self.coord(p, 2)];
        let i = self.index(c);
        self.cells[i].push(id);
    }

    /// Calls `f` with every grain id in the cells within one cell of `p` (a superset of the
    /// grains closer than one cell width), in a fixed order.
    pub fn for_each_near(&self, p: [f64; 3], mut f: impl FnMut(u32)) {
        let c = [self.coord(p, 0), self.coord(p, 1), self.coord(p, 2)];
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(self.dims[2] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(self.dims[1] - 1) {
                for x in c[0].saturating_sub(1)..=(c[0] + 1).min(self.dims[0] - 1) {
                    for &id in &self.cells[self.index([x, y, z])] {
                        f(id);
                    }
                }
            }
        }
    }

    /// Calls `f` with every grain in the 3×3 column of cells around `(x, y)`, from the top
    /// layer of cells down, with the upper edge of each layer; `f` returns `false` to stop.
    pub fn for_each_in_column_downward(&self, x: f64, y: f64, mut f: impl FnMut(u32, f64) -> bool) {
        let p = [x, y, 0.0];
        let (cx, cy) = (self.coord(p, 0), self.coord(p, 1));
        for z in (0..self.dims[2]).rev() {
            let top = self.origin[2] + (z + 1) as f64 * self.cell;
            for yy in cy.saturating_sub(1)..=(cy + 1).min(self.dims[1] - 1) {
                for xx in cx.saturating_sub(1)..=(cx + 1).min(self.dims[0] - 1) {
                    for &id in &self.cells[self.index([xx, yy, z])] {
                        if !f(id, top) {
                            return;
                        }
                    }
                }
            }
        }
    }
}
