//! The CDR codec of the binary messages (encapsulation 00 01 00 00: plain little-endian CDR, as
//! ROS 2 writes it): a writer and its mirror, the reader, whose errors are strings for the
//! caller to wrap.

/// Little-endian CDR writer (encapsulation 00 01 00 00; alignment relative to the byte after it).
pub(crate) struct Cdr<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> Cdr<'a> {
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        Cdr { buf }
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    pub fn u8(&mut self, x: u8) {
        self.buf.push(x);
    }
    pub fn u32(&mut self, x: u32) {
        self.align(4);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn u64(&mut self, x: u64) {
        self.align(8);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.align(8);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn len(&mut self, n: usize) {
        self.align(4);
        self.buf.extend_from_slice(&(n as u32).to_le_bytes());
    }
    pub fn f64s(&mut self, xs: impl ExactSizeIterator<Item = f64>) {
        self.len(xs.len());
        self.align(8);
        for x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn u32s(&mut self, xs: impl ExactSizeIterator<Item = u32>) {
        self.len(xs.len());
        for x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn i32s(&mut self, xs: impl ExactSizeIterator<Item = i32>) {
        self.len(xs.len());
        for x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn u8s(&mut self, xs: &[u8]) {
        self.len(xs.len());
        self.buf.extend_from_slice(xs);
    }
}

/// Little-endian CDR reader, the mirror of [`Cdr`].
pub(crate) struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

pub(crate) type CdrResult<T> = Result<T, String>;

impl<'a> CdrReader<'a> {
    pub fn new(data: &'a [u8]) -> CdrResult<Self> {
        if data.len() < 4 || data[..2] != [0x00, 0x01] {
            return Err("payload is not little-endian CDR (encapsulation 00 01)".into());
        }
        Ok(CdrReader { data, pos: 4 })
    }
    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }
    fn take(&mut self, n: usize) -> CdrResult<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(format!(
                "payload ends at byte {} but a field needs bytes {}..{}",
                self.data.len(),
                self.pos,
                self.pos.saturating_add(n)
            )),
        }
    }
    pub fn u8(&mut self) -> CdrResult<u8> {
        Ok(self.take(1)?[0])
    }
    pub fn u32(&mut self) -> CdrResult<u32> {
        self.align(4);
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    pub fn u64(&mut self) -> CdrResult<u64> {
        self.align(8);
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    pub fn f64(&mut self) -> CdrResult<f64> {
        self.align(8);
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    /// A sequence's element count (what `peek` reads of a batch without its arrays).
    pub(super) fn len(&mut self) -> CdrResult<usize> {
        self.align(4);
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")) as usize)
    }
    pub fn f64s(&mut self) -> CdrResult<Vec<f64>> {
        let n = self.len()?;
        self.align(8);
        let bytes = self.take(n.checked_mul(8).ok_or("sequence too long")?)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }
    pub fn u32s(&mut self) -> CdrResult<Vec<u32>> {
        let n = self.len()?;
        let bytes = self.take(n.checked_mul(4).ok_or("sequence too long")?)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect())
    }
    pub fn i32s(&mut self) -> CdrResult<Vec<i32>> {
        Ok(self.u32s()?.into_iter().map(|x| x as i32).collect())
    }
    pub fn u8s(&mut self) -> CdrResult<Vec<u8>> {
        let n = self.len()?;
        Ok(self.take(n)?.to_vec())
    }
}
