//! The binary body formats, little- and big-endian (one reader, the byte
//! order a const parameter): values back to back, read from the shared buffer.

use super::body::{Decode, Fail, Read1};
use super::header::Scalar;
use super::source::Source;

/// The binary formats; `BIG` selects big-endian.
pub(super) struct Binary<'a, const BIG: bool> {
    pub(super) src: &'a mut Source,
}

impl<const BIG: bool> Binary<'_, BIG> {
    fn bytes<const N: usize>(&mut self) -> Read1<[u8; N]> {
        if self.src.available() < N && !self.src.ensure(N)? {
            return Err(Fail::Eof);
        }
        let mut a = [0u8; N];
        a.copy_from_slice(&self.src.buf[self.src.pos..self.src.pos + N]);
        self.src.pos += N;
        Ok(a)
    }

    fn value(&mut self, t: Scalar) -> Read1<Value> {
        macro_rules! num {
            ($ty:ty, $n:literal) => {{
                let b = self.bytes::<$n>()?;
                if BIG {
                    <$ty>::from_be_bytes(b)
                } else {
                    <$ty>::from_le_bytes(b)
                }
            }};
        }
        Ok(match t {
            Scalar::I8 => Value::Int(i64::from(num!(i8, 1))),
            Scalar::U8 => Value::Int(i64::from(num!(u8, 1))),
            Scalar::I16 => Value::Int(i64::from(num!(i16, 2))),
            Scalar::U16 => Value::Int(i64::from(num!(u16, 2))),
            Scalar::I32 => Value::Int(i64::from(num!(i32, 4))),
            Scalar::U32 => Value::Int(i64::from(num!(u32, 4))),
            Scalar::F32 => Value::Float(f64::from(num!(f32, 4))),
            Scalar::F64 => Value::Float(num!(f64, 8)),
        })
    }
}

enum Value {
    Int(i64),
    Float(f64),
}

impl<const BIG: bool> Decode for Binary<'_, BIG> {
    fn begin(&mut self) -> Read1<()> {
        Ok(())
    }

    fn end(&mut self) -> Read1<()> {
        Ok(())
    }

    fn float(&mut self, t: Scalar) -> Read1<f64> {
        Ok(match self.value(t)? {
            Value::Int(i) => i as f64,
            Value::Float(f) => f,
        })
    }

    fn int(&mut self, t: Scalar) -> Read1<i64> {
        match self.value(t)? {
            Value::Int(i) => Ok(i),
            Value::Float(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(f as i64),
            Value::Float(f) => Err(Fail::Bad(format!("{f} is not an integer"))),
        }
    }

    fn skip(&mut self, t: Scalar, n: u64) -> Read1<()> {
        let mut left = (t.size() as u64).saturating_mul(n);
        while left > 0 {
            if self.src.available() == 0 && !self.src.refill()? {
                return Err(Fail::Eof);
            }
            let step = left.min(self.src.available() as u64);
            self.src.pos += step as usize;
            left -= step;
        }
        Ok(())
    }

    fn trailing(&mut self) -> Read1<bool> {
        Ok(self.src.ensure(1)?)
    }
}
