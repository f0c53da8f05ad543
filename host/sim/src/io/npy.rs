//! `.npy` arrays of float32, written atomically and read back.

use npyz::WriterBuilder;
use std::path::Path;

use super::atomic::{WriteError, write_atomically};

/// Writes `data` (row-major, `shape` long) as a float32 `.npy` array.
pub fn write_f32(path: &Path, shape: &[u64], data: &[f32]) -> Result<(), WriteError> {
    let expected: u64 = shape.iter().product();
    if expected != data.len() as u64 {
        return Err(WriteError::Encode {
            path: path.into(),
            reason: format!(
                "shape {shape:?} holds {expected} values but {} were given",
                data.len()
            ),
        });
    }
    write_atomically(path, |w| {
        let mut writer = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(w)
            .begin_nd()?;
        writer.extend(data.iter().copied())?;
        writer.finish()
    })
}

/// The `.npy` array in `bytes`, its header read and its shape checked
/// against the bytes there are, so no header sizes an allocation past its
/// file; the problem in words otherwise.
pub fn open(bytes: &[u8]) -> Result<npyz::NpyFile<&[u8]>, String> {
    let array = npyz::NpyFile::new(bytes).map_err(|e| e.to_string())?;
    let shape = array.shape();
    let needed = array
        .dtype()
        .num_bytes()
        .and_then(|size| shape.iter().try_fold(size as u64, |n, &d| n.checked_mul(d)));
    match needed {
        Some(needed) if needed <= bytes.len() as u64 => Ok(array),
        _ => Err(format!(
            "its header's shape {shape:?} needs more data than the file's {} bytes",
            bytes.len()
        )),
    }
}

/// Reads a float32 `.npy` array of exactly `shape`; the problem in words otherwise.
pub fn read_f32(path: &Path, shape: &[usize]) -> Result<Vec<f32>, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let array = open(&bytes)?;
    let found: Vec<usize> = array.shape().iter().map(|&d| d as usize).collect();
    if found != shape {
        return Err(format!("shape {found:?}, expected {shape:?}"));
    }
    array.into_vec::<f32>().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_read_back_with_their_shape() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.npy");
        let data: Vec<f32> = (0..24).map(|k| k as f32 * 0.5).collect();
        write_f32(&path, &[2, 4, 3], &data).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let array = npyz::NpyFile::new(&bytes[..]).unwrap();
        assert_eq!(array.shape(), &[2, 4, 3]);
        assert_eq!(array.into_vec::<f32>().unwrap(), data);
        assert_eq!(read_f32(&path, &[2, 4, 3]).unwrap(), data);
        let other = read_f32(&path, &[2, 12]).unwrap_err();
        assert!(other.contains("[2, 4, 3]"), "{other}");
        let wrong = write_f32(&path, &[5], &data).unwrap_err();
        assert!(wrong.to_string().contains("holds 5 values but 24"));
    }
}
