//! Accessors read from buffer views: every byte range checked against the
//! buffer before it is read, strides and sparse substitution applied,
//! (normalised) integer components converted, so that a malformed file is an
//! error naming the accessor and never a panic or an unbounded allocation.

use ::gltf::accessor::{DataType, Dimensions};

use crate::error::{Result, SceneError};

use super::Loader;

/// Which accessor, for messages: "mesh `Box` primitive 0 NORMAL accessor 3".
pub(super) struct Ctx<'c> {
    pub(super) prim: &'c str,
    pub(super) what: &'c str,
}

impl Ctx<'_> {
    fn element(&self, acc: &::gltf::Accessor<'_>) -> String {
        format!("{} {} accessor {}", self.prim, self.what, acc.index())
    }
}

impl Loader<'_> {
    /// The bytes of a buffer view, checked against its buffer.
    pub(super) fn view_bytes(
        &self,
        view: &::gltf::buffer::View<'_>,
    ) -> std::result::Result<&[u8], String> {
        let buffer = self
            .buffers
            .get(view.buffer().index())
            .ok_or_else(|| format!("buffer {} does not exist", view.buffer().index()))?;
        view.offset()
            .checked_add(view.length())
            .and_then(|end| buffer.get(view.offset()..end))
            .ok_or_else(|| {
                format!(
                    "bufferView {} (bytes {}..+{}) lies outside buffer {} ({} bytes)",
                    view.index(),
                    view.offset(),
                    view.length(),
                    view.buffer().index(),
                    buffer.len()
                )
            })
    }

    /// `count` elements of `size` bytes at `offset` with `stride`, checked.
    fn strided(
        bytes: &[u8],
        offset: usize,
        stride: usize,
        count: usize,
        size: usize,
    ) -> std::result::Result<&[u8], String> {
        if count == 0 {
            return Ok(&[]);
        }
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(size));
        end.and_then(|end| bytes.get(offset..end)).ok_or_else(|| {
            format!(
                "{count} elements of {size} bytes every {stride} from byte {offset} overrun the bufferView ({} bytes)",
                bytes.len()
            )
        })
    }

    /// Reads an accessor's components (`count × dims` values, row by row),
    /// converting each with `read` (which gets exactly one component's
    /// bytes), applying sparse substitution.
    fn components<T: Copy + Default>(
        &self,
        acc: &::gltf::Accessor<'_>,
        dims: Dimensions,
        ctx: &Ctx<'_>,
        read: impl Fn(&[u8]) -> T,
    ) -> Result<Vec<T>> {
        let err = |m: String| SceneError::parse(self.path, ctx.element(acc), m);
        if acc.dimensions() != dims {
            return Err(err(format!(
                "type {:?}, expected {dims:?}",
                acc.dimensions()
            )));
        }
        let n = dims.multiplicity();
        let csize = acc.data_type().size();
        let esize = n * csize;
        let count = acc.count();
        let mut out: Vec<T>;
        match acc.view() {
            Some(view) => {
                let bytes = self.view_bytes(&view).map_err(err)?;
                let stride = view.stride().unwrap_or(esize);
                if stride < esize {
                    return Err(err(format!(
                        "byteStride {stride} is less than the element size {esize}"
                    )));
                }
                let data = Self::strided(bytes, acc.offset(), stride, count, esize).map_err(err)?;
                out = Vec::with_capacity(count * n);
                for i in 0..count {
                    let e = &data[i * stride..i * stride + esize];
                    out.extend(e.chunks_exact(csize).map(&read));
                }
            }
            None => {
                if acc.sparse().is_none() {
                    return Err(err("has neither a bufferView nor sparse values".into()));
                }
                // All zeros but for the sparse values: bound the allocation
                // by what the file holds.
                let held: usize = self.buffers.iter().map(Vec::len).sum();
                if count > held.max(1024) {
                    return Err(err(format!(
                        "sparse accessor of {count} elements without a bufferView exceeds the file's {held} buffer bytes"
                    )));
                }
                out = vec![T::default(); count * n];
            }
        }
        if let Some(sparse) = acc.sparse() {
            let k = sparse.count();
            let indices = sparse.indices();
            let iview = indices.view();
            let isize = indices.index_type().size();
            let ibytes = self.view_bytes(&iview).map_err(err)?;
            let idata = Self::strided(ibytes, indices.offset(), isize, k, isize).map_err(err)?;
            let values = sparse.values();
            let vview = values.view();
            let vbytes = self.view_bytes(&vview).map_err(err)?;
            let vdata = Self::strided(vbytes, values.offset(), esize, k, esize).map_err(err)?;
            for (j, ib) in idata.chunks_exact(isize).enumerate() {
                let idx = match ib.len() {
                    1 => usize::from(ib[0]),
                    2 => usize::from(u16::from_le_bytes([ib[0], ib[1]])),
                    _ => u32::from_le_bytes([ib[0], ib[1], ib[2], ib[3]]) as usize,
                };
                if idx >= count {
                    return Err(err(format!(
                        "sparse index {idx} out of range ({count} elements)"
                    )));
                }
                let v = &vdata[j * esize..(j + 1) * esize];
                for (c, cb) in v.chunks_exact(csize).enumerate() {
                    out[idx * n + c] = read(cb);
                }
            }
        }
        Ok(out)
    }

    /// Reads a float attribute of `dims`, converting (normalised) integers
    /// per the glTF specification (KHR_mesh_quantization files use them).
    pub(super) fn floats(
        &self,
        acc: &::gltf::Accessor<'_>,
        dims: Dimensions,
        ctx: &Ctx<'_>,
    ) -> Result<Vec<f32>> {
        let norm = acc.normalized();
        match acc.data_type() {
            DataType::F32 => self.components(acc, dims, ctx, |b| {
                f32::from_le_bytes([b[0], b[1], b[2], b[3]])
            }),
            DataType::U8 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(b[0]);
                if norm { v / 255.0 } else { v }
            }),
            DataType::I8 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(b[0] as i8);
                if norm { (v / 127.0).max(-1.0) } else { v }
            }),
            DataType::U16 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(u16::from_le_bytes([b[0], b[1]]));
                if norm { v / 65535.0 } else { v }
            }),
            DataType::I16 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(i16::from_le_bytes([b[0], b[1]]));
                if norm { (v / 32767.0).max(-1.0) } else { v }
            }),
            DataType::U32 => Err(SceneError::parse(
                self.path,
                ctx.element(acc),
                "component type UNSIGNED_INT is not allowed for vertex attributes",
            )),
        }
    }

    pub(super) fn indices(&self, acc: &::gltf::Accessor<'_>, ctx: &Ctx<'_>) -> Result<Vec<u32>> {
        match acc.data_type() {
            DataType::U8 => self.components(acc, Dimensions::Scalar, ctx, |b| u32::from(b[0])),
            DataType::U16 => self.components(acc, Dimensions::Scalar, ctx, |b| {
                u32::from(u16::from_le_bytes([b[0], b[1]]))
            }),
            DataType::U32 => self.components(acc, Dimensions::Scalar, ctx, |b| {
                u32::from_le_bytes([b[0], b[1], b[2], b[3]])
            }),
            t => Err(SceneError::parse(
                self.path,
                ctx.element(acc),
                format!("component type {t:?}, expected an unsigned integer"),
            )),
        }
    }
}
