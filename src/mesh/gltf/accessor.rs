//! glTF accessors: any component type, normalized (`KHR_mesh_quantization`) or not, strides,
//! sparse substitution, every byte range checked before anything is allocated.

use std::borrow::Cow;
use std::path::Path;

use ::gltf::json::accessor::{ComponentType, GenericComponentType, IndexComponentType, Type};
use ::gltf::json::validation::Checked;

use super::MAX_UNBACKED_ELEMENTS;
use super::container::Root;
use crate::error::{Error, Result};

// -------------------------------------------------------------------------------- accessors

/// Reads accessors from loaded buffers, every range checked before use.
pub(super) struct Reader<'r, 'a> {
    pub(super) path: &'r Path,
    pub(super) root: &'r Root,
    pub(super) buffers: &'r [Option<Cow<'a, [u8]>>],
    /// Elements of bufferless accessors decoded so far (see [`MAX_UNBACKED_ELEMENTS`]).
    pub(super) unbacked: std::cell::Cell<u64>,
}

/// What an accessor is read for: decides the types it may have.
#[derive(Clone, Copy)]
pub(super) enum Purpose {
    Positions,
    Indices,
}

impl Reader<'_, '_> {
    pub(super) fn bad(&self, detail: String) -> Error {
        Error::parse(self.path, detail)
    }

    /// The bytes of buffer view `vi` and its stride.
    pub(super) fn view(&self, vi: usize, who: &str) -> Result<(&[u8], Option<usize>)> {
        let v = self.root.buffer_views.get(vi).ok_or_else(|| {
            self.bad(format!(
                "{who} uses bufferView {vi}, but there are only {}",
                self.root.buffer_views.len()
            ))
        })?;
        let bi = v.buffer.value();
        let Some(Some(buf)) = self.buffers.get(bi) else {
            return Err(self.bad(format!(
                "bufferView {vi} uses buffer {bi}, but there are only {}",
                self.root.buffers.len()
            )));
        };
        let off = v.byte_offset.map_or(0, |o| o.0);
        let len = v.byte_length.0;
        let end = off.checked_add(len).filter(|&e| e <= buf.len() as u64);
        let Some(end) = end else {
            return Err(self.bad(format!(
                "bufferView {vi} covers bytes {off}..{} of buffer {bi}, which has {} bytes",
                off as u128 + len as u128,
                buf.len()
            )));
        };
        Ok((&buf[off as usize..end as usize], v.byte_stride.map(|s| s.0)))
    }

    /// Checks that `count` elements of `elem` bytes, `stride` apart from `offset`, fit in `len`
    /// bytes (before anything is allocated).
    pub(super) fn check_fits(
        &self,
        who: &str,
        offset: u64,
        stride: u64,
        elem: u64,
        count: u64,
        len: usize,
    ) -> Result<()> {
        if count == 0 {
            return Ok(());
        }
        let need = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem));
        match need {
            Some(n) if n <= len as u64 => Ok(()),
            _ => Err(self.bad(format!(
                "{who}: {count} elements of {elem} bytes, {stride} apart from byte {offset}, \
                 need {} bytes, but its bufferView has {len}",
                (count as u128 - 1) * stride as u128 + offset as u128 + elem as u128
            ))),
        }
    }

    /// Reads accessor `ai` as `f64` components (`count * components` values), with sparse
    /// substitution and normalization applied.
    pub(super) fn read(&self, ai: usize, purpose: Purpose, who: &str) -> Result<Vec<f64>> {
        let a = self.root.accessors.get(ai).ok_or_else(|| {
            self.bad(format!(
                "{who} uses accessor {ai}, but there are only {}",
                self.root.accessors.len()
            ))
        })?;
        let who = format!("accessor {ai} ({who})");
        let Checked::Valid(ty) = a.type_ else {
            return Err(self.bad(format!("{who} has an unknown type")));
        };
        let Checked::Valid(GenericComponentType(ct)) = a.component_type else {
            return Err(self.bad(format!("{who} has an unknown componentType")));
        };
        match purpose {
            Purpose::Positions if ty != Type::Vec3 => {
                return Err(self.bad(format!("{who} is {ty:?}, POSITION must be VEC3")));
            }
            Purpose::Indices
                if ty != Type::Scalar
                    || !matches!(
                        ct,
                        ComponentType::U8 | ComponentType::U16 | ComponentType::U32
                    )
                    || a.normalized =>
            {
                return Err(self.bad(format!(
                    "{who} is {ty:?} of {ct:?}{}; indices must be unsigned integer scalars",
                    if a.normalized { " normalized" } else { "" }
                )));
            }
            _ => {}
        }
        if a.normalized && matches!(ct, ComponentType::F32 | ComponentType::U32) {
            return Err(self.bad(format!(
                "{who} is normalized {ct:?}, which glTF does not allow"
            )));
        }
        let n = ty.multiplicity();
        let size = ct.size();
        let elem = (n * size) as u64;
        let count = a.count.0;
        let mut vals: Vec<f64>;
        match a.buffer_view {
            Some(vi) => {
                let (bytes, stride) = self.view(vi.value(), &who)?;
                let stride = stride.map_or(elem, |s| s as u64);
                if stride < elem {
                    return Err(self.bad(format!(
                        "{who}: byteStride {stride} is smaller than its {elem}-byte element"
                    )));
                }
                let offset = a.byte_offset.map_or(0, |o| o.0);
                self.check_fits(&who, offset, stride, elem, count, bytes.len())?;
                // The check bounds count by the data length, so this allocation is backed.
                vals = Vec::with_capacity(count as usize * n);
                decode(
                    bytes,
                    offset as usize,
                    stride as usize,
                    count as usize,
                    n,
                    ct,
                    &mut vals,
                );
            }
            None => {
                let total = self.unbacked.get().saturating_add(count);
                if total > MAX_UNBACKED_ELEMENTS {
                    return Err(Error::unsupported(
                        self.path,
                        format!(
                            "{who} declares {count} elements without a bufferView; more than \
                             {MAX_UNBACKED_ELEMENTS} elements not backed by data (in all such \
                             accessors the file's primitives read, together: {total}) are refused"
                        ),
                    ));
                }
                self.unbacked.set(total);
                vals = vec![0.0; count as usize * n];
            }
        }
        if let Some(sp) = &a.sparse {
            let sc = sp.count.0;
            if sc > count {
                return Err(self.bad(format!(
                    "{who}: sparse count {sc} exceeds the accessor count {count}"
                )));
            }
            let Checked::Valid(IndexComponentType(ict)) = sp.indices.component_type else {
                return Err(self.bad(format!(
                    "{who}: sparse indices have an unknown componentType"
                )));
            };
            let (ib, _) = self.view(sp.indices.buffer_view.value(), &who)?;
            let ioff = sp.indices.byte_offset.0;
            let isize = ict.size() as u64;
            self.check_fits(
                &format!("{who} sparse indices"),
                ioff,
                isize,
                isize,
                sc,
                ib.len(),
            )?;
            let mut idx = Vec::with_capacity(sc as usize);
            decode(
                ib,
                ioff as usize,
                isize as usize,
                sc as usize,
                1,
                ict,
                &mut idx,
            );
            let (vb, _) = self.view(sp.values.buffer_view.value(), &who)?;
            let voff = sp.values.byte_offset.0;
            self.check_fits(
                &format!("{who} sparse values"),
                voff,
                elem,
                elem,
                sc,
                vb.len(),
            )?;
            let mut sv = Vec::with_capacity(sc as usize * n);
            decode(
                vb,
                voff as usize,
                elem as usize,
                sc as usize,
                n,
                ct,
                &mut sv,
            );
            for (k, &i) in idx.iter().enumerate() {
                if i >= count as f64 {
                    return Err(self.bad(format!(
                        "{who}: sparse index {i} (entry {k}) is not below the count {count}"
                    )));
                }
                let i = i as usize;
                vals[i * n..(i + 1) * n].copy_from_slice(&sv[k * n..(k + 1) * n]);
            }
        }
        if a.normalized {
            // The normalized-integer conversions of the glTF 2.0 spec ("Animations") and of
            // KHR_mesh_quantization, the same as OpenGL's.
            let f: fn(f64) -> f64 = match ct {
                ComponentType::I8 => |c| (c / 127.0).max(-1.0),
                ComponentType::U8 => |c| c / 255.0,
                ComponentType::I16 => |c| (c / 32767.0).max(-1.0),
                _ => |c| c / 65535.0,
            };
            vals.iter_mut().for_each(|v| *v = f(*v));
        }
        Ok(vals)
    }
}

/// Appends `count` elements of `n` components of type `ct`, `stride` bytes apart from `offset`.
/// The caller has checked that every byte is inside `bytes`.
pub(super) fn decode(
    bytes: &[u8],
    offset: usize,
    stride: usize,
    count: usize,
    n: usize,
    ct: ComponentType,
    out: &mut Vec<f64>,
) {
    fn run<const S: usize>(
        bytes: &[u8],
        offset: usize,
        stride: usize,
        count: usize,
        n: usize,
        out: &mut Vec<f64>,
        conv: fn([u8; S]) -> f64,
    ) {
        for i in 0..count {
            let base = offset + i * stride;
            for c in 0..n {
                let at = base + c * S;
                let mut b = [0u8; S];
                b.copy_from_slice(&bytes[at..at + S]);
                out.push(conv(b));
            }
        }
    }
    match ct {
        ComponentType::I8 => run::<1>(bytes, offset, stride, count, n, out, |b| {
            f64::from(b[0] as i8)
        }),
        ComponentType::U8 => run::<1>(bytes, offset, stride, count, n, out, |b| f64::from(b[0])),
        ComponentType::I16 => run::<2>(bytes, offset, stride, count, n, out, |b| {
            f64::from(i16::from_le_bytes(b))
        }),
        ComponentType::U16 => run::<2>(bytes, offset, stride, count, n, out, |b| {
            f64::from(u16::from_le_bytes(b))
        }),
        ComponentType::U32 => run::<4>(bytes, offset, stride, count, n, out, |b| {
            f64::from(u32::from_le_bytes(b))
        }),
        ComponentType::F32 => run::<4>(bytes, offset, stride, count, n, out, |b| {
            f64::from(f32::from_le_bytes(b))
        }),
    }
}
