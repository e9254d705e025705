//! A little-endian byte form for the solver's state (`SolverState`), so
//! that an archive can keep it beside a step's particles. Each field is a
//! length and its values; a version byte comes first.

use nalgebra::{Vector2, Vector3};

use crate::error::SimError;

/// The form's version; a state of another is refused.
pub(crate) const VERSION: u8 = 1;

/// Appends fields.
#[derive(Debug, Default)]
pub(crate) struct Writer(pub Vec<u8>);

impl Writer {
    pub fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
    }
    pub fn f32s(&mut self, v: &[f32]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|&x| self.f32(x));
    }
    pub fn bools(&mut self, v: &[bool]) {
        self.u64(v.len() as u64);
        self.0.extend(v.iter().map(|&b| u8::from(b)));
    }
    pub fn v3s(&mut self, v: &[Vector3<f32>]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|p| p.iter().for_each(|&x| self.f32(x)));
    }
    pub fn v2s(&mut self, v: &[Vector2<f32>]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|p| p.iter().for_each(|&x| self.f32(x)));
    }
}

/// Reads fields back; running out, or a length past the end, is an error.
#[derive(Debug)]
pub(crate) struct Reader<'a>(pub &'a [u8]);

fn bad(why: &str) -> SimError {
    SimError::BadSolverState { why: why.to_string() }
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], SimError> {
        if self.0.len() < n {
            return Err(bad("it ends early"));
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }
    pub fn u8(&mut self) -> Result<u8, SimError> {
        Ok(self.take(1)?[0])
    }
    pub fn u64(&mut self) -> Result<u64, SimError> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().map_err(|_| bad("it ends early"))?))
    }
    pub fn f32(&mut self) -> Result<f32, SimError> {
        let b = self.take(4)?;
        Ok(f32::from_le_bytes(b.try_into().map_err(|_| bad("it ends early"))?))
    }
    fn len(&mut self, each: usize) -> Result<usize, SimError> {
        let n = usize::try_from(self.u64()?).map_err(|_| bad("a length is too large"))?;
        if n.checked_mul(each).is_none_or(|b| b > self.0.len()) {
            return Err(bad("a length runs past its end"));
        }
        Ok(n)
    }
    pub fn u32s(&mut self) -> Result<Vec<u32>, SimError> {
        let n = self.len(4)?;
        let b = self.take(4 * n)?;
        Ok(b.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }
    pub fn f32s(&mut self) -> Result<Vec<f32>, SimError> {
        let n = self.len(4)?;
        (0..n).map(|_| self.f32()).collect()
    }
    pub fn bools(&mut self) -> Result<Vec<bool>, SimError> {
        let n = self.len(1)?;
        Ok(self.take(n)?.iter().map(|&b| b != 0).collect())
    }
    pub fn v3s(&mut self) -> Result<Vec<Vector3<f32>>, SimError> {
        let n = self.len(12)?;
        (0..n).map(|_| Ok(Vector3::new(self.f32()?, self.f32()?, self.f32()?))).collect()
    }
    pub fn v2s(&mut self) -> Result<Vec<Vector2<f32>>, SimError> {
        let n = self.len(8)?;
        (0..n).map(|_| Ok(Vector2::new(self.f32()?, self.f32()?))).collect()
    }
}
