//! `AttentionWeights`: every block's attention of one decision, as plain
//! numbers a viewer can index (which patch looks where, which sub-goal each
//! observation patch reads), taken from the network's capture.

/// One block's weights. P patches, H heads, S sub-goal frames.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockWeights {
    /// The observation's space attention, `[H][P query][P key]`.
    pub space: Vec<f32>,
    /// Time self-attention among the sub-goals at each patch position,
    /// `[P][H][S query][S key]`, if the model has time attention.
    pub time: Option<Vec<f32>>,
    /// Cross-attention from each observation patch to the sub-goal frames,
    /// `[P][H][S]`, if the model has time attention.
    pub cross: Option<Vec<f32>>,
}

/// Every block's attention for one observation.
#[derive(Debug, Clone, PartialEq)]
pub struct AttentionWeights {
    /// Heads per attention.
    pub heads: usize,
    /// Patches per side: P = grid x grid, patch (row, col) is `row * grid + col`.
    pub grid: usize,
    /// Sub-goal frames.
    pub subgoals: usize,
    /// Which of the demonstration's frames the sub-goals were (S indices).
    pub frames: Vec<usize>,
    /// Per block, first to last.
    pub blocks: Vec<BlockWeights>,
}

/// Which head to read: one, or the mean over all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// The mean over heads.
    Mean,
    /// One head (0-based).
    One(usize),
}

impl AttentionWeights {
    /// P, the patches of a frame.
    pub fn patches(&self) -> usize {
        self.grid * self.grid
    }

    /// The heads `head` stands for, within range.
    fn heads_of(&self, head: Head) -> Vec<usize> {
        match head {
            Head::Mean => (0..self.heads).collect(),
            Head::One(h) if h < self.heads => vec![h],
            Head::One(_) => Vec::new(),
        }
    }

    /// The mean over `heads` of `len` values at `at(h) + k`.
    fn mean_over(&self, head: Head, len: usize, at: impl Fn(usize) -> usize, data: &[f32]) -> Option<Vec<f32>> {
        let hs = self.heads_of(head);
        if hs.is_empty() || hs.iter().any(|&h| at(h) + len > data.len()) {
            return None;
        }
        Some((0..len).map(|k| hs.iter().map(|&h| data[at(h) + k]).sum::<f32>() / hs.len() as f32).collect())
    }

    /// Where observation patch `patch` looks within the observation in
    /// block `block`: P weights summing to 1.
    pub fn space_row(&self, block: usize, head: Head, patch: usize) -> Option<Vec<f32>> {
        let p = self.patches();
        let b = self.blocks.get(block)?;
        (patch < p).then_some(())?;
        self.mean_over(head, p, |h| (h * p + patch) * p, &b.space)
    }

    /// How observation patch `patch` weighs the S sub-goal frames in block
    /// `block`: S weights summing to 1.
    pub fn cross_row(&self, block: usize, head: Head, patch: usize) -> Option<Vec<f32>> {
        let (p, s) = (self.patches(), self.subgoals);
        let cross = self.blocks.get(block)?.cross.as_ref()?;
        (patch < p).then_some(())?;
        self.mean_over(head, s, |h| (patch * self.heads + h) * s, cross)
    }

    /// The weight every observation patch gives sub-goal frame `subgoal` in
    /// block `block`: a P-value map over the observation.
    pub fn cross_map(&self, block: usize, head: Head, subgoal: usize) -> Option<Vec<f32>> {
        (subgoal < self.subgoals).then_some(())?;
        (0..self.patches()).map(|p| self.cross_row(block, head, p).map(|r| r[subgoal])).collect()
    }

    /// The time self-attention at patch position `patch` in block `block`:
    /// S x S, row `i` is how sub-goal `i` weighs the others.
    pub fn time_matrix(&self, block: usize, head: Head, patch: usize) -> Option<Vec<f32>> {
        let (p, s) = (self.patches(), self.subgoals);
        let time = self.blocks.get(block)?.time.as_ref()?;
        (patch < p).then_some(())?;
        self.mean_over(head, s * s, |h| (patch * self.heads + h) * s * s, time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 heads, a 2 x 2 grid, 3 sub-goals, weights that say where they come from.
    fn weights() -> AttentionWeights {
        let (h, p, s) = (2, 4, 3);
        let space = (0..h * p * p).map(|i| i as f32).collect();
        let cross = (0..p * h * s).map(|i| i as f32).collect();
        let time = (0..p * h * s * s).map(|i| i as f32).collect();
        AttentionWeights {
            heads: h,
            grid: 2,
            subgoals: s,
            frames: vec![1, 2, 3],
            blocks: vec![BlockWeights { space, time: Some(time), cross: Some(cross) }],
        }
    }

    #[test]
    fn rows_read_the_documented_layout() {
        let w = weights();
        // space [H][P][P]: head 1, patch 2 starts at (1 * 4 + 2) * 4 = 24.
        assert_eq!(w.space_row(0, Head::One(1), 2), Some(vec![24.0, 25.0, 26.0, 27.0]));
        // The mean of heads 0 (8..12) and 1 (24..28).
        assert_eq!(w.space_row(0, Head::Mean, 2), Some(vec![16.0, 17.0, 18.0, 19.0]));
        // cross [P][H][S]: patch 3, head 0 starts at (3 * 2 + 0) * 3 = 18.
        assert_eq!(w.cross_row(0, Head::One(0), 3), Some(vec![18.0, 19.0, 20.0]));
        assert_eq!(w.cross_map(0, Head::One(0), 1), Some(vec![1.0, 7.0, 13.0, 19.0]));
        // time [P][H][S][S]: patch 1, head 1 starts at (1 * 2 + 1) * 9 = 27.
        assert_eq!(w.time_matrix(0, Head::One(1), 1).unwrap()[0], 27.0);
    }

    #[test]
    fn out_of_range_reads_nothing() {
        let w = weights();
        assert_eq!(w.space_row(1, Head::Mean, 0), None, "no block 1");
        assert_eq!(w.space_row(0, Head::One(2), 0), None, "no head 2");
        assert_eq!(w.cross_row(0, Head::Mean, 4), None, "no patch 4");
        assert_eq!(w.cross_map(0, Head::Mean, 3), None, "no sub-goal 3");
    }
}
