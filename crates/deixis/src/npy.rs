//! Reading and writing the authors' `.npy` arrays (NumPy's format, via npyz).

use std::io::BufReader;
use std::path::Path;

use npyz::{DType, Order, WriterBuilder};

/// A row-major float64 array read from an `.npy` file.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayF64 {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

/// Errors name the file and what is wrong with it.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    #[error("{path}: cannot read: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: expected a float64 array, found dtype {found}")]
    DType { path: String, found: String },
    #[error("{path}: expected shape {expected}, found {found:?}")]
    Shape { path: String, expected: String, found: Vec<u64> },
    #[error("{path}: Fortran-ordered arrays are not supported; save with C order")]
    Order { path: String },
}

/// Reads a float64 (or float32, widened) array; `expected` is a shape check
/// where `None` entries accept any length.
pub fn read_f64(path: &Path, expected: &[Option<usize>]) -> Result<ArrayF64, NpyError> {
    let p = path.display().to_string();
    let io = |source| NpyError::Io { path: p.clone(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    let npy = npyz::NpyFile::new(BufReader::new(file)).map_err(io)?;
    let shape: Vec<u64> = npy.shape().to_vec();
    let shape_ok = shape.len() == expected.len() && shape.iter().zip(expected).all(|(s, e)| e.is_none_or(|e| *s as usize == e));
    if !shape_ok {
        let expected = format!("{:?}", expected.iter().map(|e| e.map_or("*".into(), |v| v.to_string())).collect::<Vec<_>>());
        return Err(NpyError::Shape { path: p, expected, found: shape });
    }
    if npy.order() == Order::Fortran && shape.len() > 1 {
        return Err(NpyError::Order { path: p });
    }
    let dtype = npy.dtype();
    let type_str = match &dtype {
        DType::Plain(t) => t.clone(),
        other => return Err(NpyError::DType { path: p, found: format!("{other:?}") }),
    };
    let data: Vec<f64> = match type_str.to_string().trim_start_matches(['<', '>', '|', '=']) {
        "f8" => npy.into_vec::<f64>().map_err(io)?,
        "f4" => npy.into_vec::<f32>().map_err(io)?.into_iter().map(f64::from).collect(),
        "i8" => npy.into_vec::<i64>().map_err(io)?.into_iter().map(|v| v as f64).collect(),
        "i4" => npy.into_vec::<i32>().map_err(io)?.into_iter().map(f64::from).collect(),
        "u1" | "b1" => npy.into_vec::<u8>().map_err(io)?.into_iter().map(f64::from).collect(),
        _ => return Err(NpyError::DType { path: p, found: type_str.to_string() }),
    };
    Ok(ArrayF64 { shape: shape.iter().map(|&s| s as usize).collect(), data })
}

/// Reads a uint8 array of any shape (e.g. the authors' skin pixel samples).
pub fn read_u8(path: &Path) -> Result<(Vec<usize>, Vec<u8>), NpyError> {
    let p = path.display().to_string();
    let io = |source| NpyError::Io { path: p.clone(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    let npy = npyz::NpyFile::new(BufReader::new(file)).map_err(io)?;
    let shape = npy.shape().iter().map(|&s| s as usize).collect();
    let ok = matches!(npy.dtype(), DType::Plain(ref t) if t.to_string().ends_with("u1"));
    if !ok {
        return Err(NpyError::DType { path: p, found: format!("{:?}", npy.dtype()) });
    }
    Ok((shape, npy.into_vec::<u8>().map_err(io)?))
}

/// Writes a row-major float64 array.
pub fn write_f64(path: &Path, shape: &[usize], data: &[f64]) -> std::io::Result<()> {
    let shape: Vec<u64> = shape.iter().map(|&s| s as u64).collect();
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = npyz::WriteOptions::<f64>::new().default_dtype().shape(&shape).writer(file).begin_nd()?;
    w.extend(data.iter().copied())?;
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_shape_check() {
        let dir = crate::fsutil::ScratchDir::new("unit-npy").unwrap();
        let f = dir.join("a.npy");
        write_f64(&f, &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5]).unwrap();
        let a = read_f64(&f, &[Some(2), None]).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data[5], 6.5);
        let err = read_f64(&f, &[Some(3), Some(3)]).unwrap_err().to_string();
        assert!(err.contains("expected shape"), "{err}");
        std::fs::write(dir.join("bad.npy"), b"not an npy").unwrap();
        assert!(read_f64(&dir.join("bad.npy"), &[None]).is_err());
    }
}
