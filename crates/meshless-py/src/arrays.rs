//! numpy arrays in and out: `(n, D)` coordinate arrays and the CSR parts of the library's
//! vector-valued sparse operators, moved or borrowed rather than copied where the layouts
//! agree.

use crate::errors::argument;
use meshless::sparse::VecCsr;
use meshless::Point;
use numpy::ndarray::{Array2, ArrayView1};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;

/// The dimension `D` of an `(n, D)` array of `what` (2 or 3, `n ≥ 1`).
///
/// # Errors
/// A `ValueError` naming `what` and the shape it got.
pub fn dimension(array: &PyReadonlyArrayDyn<'_, f64>, what: &str) -> PyResult<usize> {
    let shape = array.shape();
    match shape {
        [n, d] if *n >= 1 && (2..=3).contains(d) => Ok(*d),
        _ => Err(argument(format!(
            "{what} must be an (n, 2) or (n, 3) array with n ≥ 1, got shape {shape:?}"
        ))),
    }
}

/// The rows of an `(n, D)` array as points (any strides).
///
/// # Errors
/// A `ValueError` naming `what` if the array is not `(n, D)`.
pub fn points<const D: usize>(
    array: &PyReadonlyArrayDyn<'_, f64>,
    what: &str,
) -> PyResult<Vec<Point<D>>> {
    if array.ndim() != 2 || array.shape()[1] != D {
        return Err(argument(format!(
            "{what} must be an (n, {D}) array, got shape {:?}",
            array.shape()
        )));
    }
    let view = array.as_array();
    Ok(view.outer_iter().map(|row| Point::from_fn(|a, _| row[a])).collect())
}

/// A 1-D array of `n` numbers named `what`.
///
/// # Errors
/// A `ValueError` naming `what` if the array is not of shape `(n,)`.
pub fn vector(array: &PyReadonlyArrayDyn<'_, f64>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    if array.shape() != [n] {
        return Err(argument(format!(
            "{what} must be an array of shape ({n},), got shape {:?}",
            array.shape()
        )));
    }
    Ok(array.as_array().iter().copied().collect())
}

/// Points as an `(n, D)` array, moving the library's buffer into numpy (no copy).
pub fn points_to_numpy<const D: usize>(
    py: Python<'_>,
    points: Vec<Point<D>>,
) -> Bound<'_, PyArray2<f64>> {
    let n = points.len();
    let flat = flatten(points);
    Array2::from_shape_vec((n, D), flat)
        .expect("n·D values for an (n, D) array")
        .into_pyarray(py)
}

/// Values laid out `components` per node as an `(n,)` array (one component) or an
/// `(n, components)` array, moving the buffer (no copy).
pub fn field_to_numpy(py: Python<'_>, values: Vec<f64>, components: usize) -> Bound<'_, PyAny> {
    if components == 1 {
        values.into_pyarray(py).into_any()
    } else {
        let n = values.len() / components;
        Array2::from_shape_vec((n, components), values)
            .expect("components values per node")
            .into_pyarray(py)
            .into_any()
    }
}

/// `Vec<Point<D>>` as the `n·D` numbers it holds, without copying.
fn flatten<const D: usize>(points: Vec<Point<D>>) -> Vec<f64> {
    let mut points = std::mem::ManuallyDrop::new(points);
    let (pointer, length, capacity) = (points.as_mut_ptr(), points.len(), points.capacity());
    // SAFETY: `Point<D>` (nalgebra's `SVector<f64, D>`) is `repr(C)` over `[[f64; D]; 1]`, so
    // an allocation of `capacity` points is one of `capacity · D` `f64`s with the same size and
    // alignment; the original vector is forgotten, so the buffer has one owner.
    unsafe { Vec::from_raw_parts(pointer.cast::<f64>(), length * D, capacity * D) }
}

/// The parts `(indptr, indices, [data_0, …, data_{D−1}])` of a [`VecCsr`] as numpy arrays, for
/// `scipy.sparse.csr_array((data_k, indices, indptr))`: the `D` components share one pattern.
///
/// With a `container` that owns `operator`, the column indices are borrowed from the library's
/// graph (no copy; the container keeps it alive and never changes it) as `int32`, the dtype
/// scipy keeps for `n, nnz < 2³¹`; without one they are converted. The row offsets (`n + 1`
/// numbers) are converted to the same dtype. The coefficients are stored node-major (`A_ij`
/// as one `D`-vector), so each component is split out once into its own contiguous array,
/// which numpy allocates and owns. Above `2³¹` entries both index arrays are `int64` copies.
pub fn csr_parts<'py, const D: usize>(
    py: Python<'py>,
    operator: &VecCsr<D>,
    container: Option<Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let graph = operator.graph();
    let small = graph.nnz() <= i32::MAX as usize && graph.n_rows() <= i32::MAX as usize;
    let (indptr, indices) = if small {
        let offsets: Vec<i32> = graph.offsets().iter().map(|&o| o as i32).collect();
        let columns = graph.indices();
        let indices = match container {
            Some(container) => {
                // SAFETY: `u32` and `i32` have one layout, and every column index is below
                // `n ≤ i32::MAX`, so the bytes read as `i32` are the same non-negative numbers.
                let signed = unsafe {
                    std::slice::from_raw_parts(columns.as_ptr().cast::<i32>(), columns.len())
                };
                let view = ArrayView1::from(signed);
                // SAFETY: the graph behind `view` is owned (through an `Arc`) by `container`,
                // which the array keeps alive, and an operator's graph is never modified
                // after construction.
                unsafe { PyArray1::borrow_from_array(&view, container) }.into_any()
            }
            None => {
                let signed: Vec<i32> = columns.iter().map(|&j| j as i32).collect();
                signed.into_pyarray(py).into_any()
            }
        };
        (offsets.into_pyarray(py).into_any(), indices)
    } else {
        let offsets: Vec<i64> = graph.offsets().iter().map(|&o| o as i64).collect();
        let columns: Vec<i64> = graph.indices().iter().map(|&j| i64::from(j)).collect();
        (
            offsets.into_pyarray(py).into_any(),
            columns.into_pyarray(py).into_any(),
        )
    };
    let values = operator.values();
    // numpy allocates the component arrays: its allocator asks Linux for huge pages on large
    // arrays, which makes the first write to them several times faster than to a Rust `Vec`
    // (page faults were most of the split's time at 10⁶ nodes).
    // SAFETY: every element of each new array is written by `split_components` before the
    // arrays are handed to Python.
    let arrays: Vec<_> = (0..D)
        .map(|_| unsafe { PyArray1::<f64>::new(py, values.len(), false) })
        .collect();
    {
        // SAFETY: the arrays were just created, are contiguous and no one else holds them.
        let mut outputs = arrays
            .iter()
            .map(|array| unsafe { array.as_slice_mut() })
            .collect::<Result<Vec<_>, _>>()
            .expect("new arrays are contiguous");
        py.detach(|| split_components(values, &mut outputs));
    }
    let data = PyList::empty(py);
    for array in arrays {
        data.append(array)?;
    }
    Ok((indptr, indices, data))
}

/// Writes component `k` of the node-major coefficients `values` into `outputs[k]` (each of
/// `values.len()` numbers) in one parallel pass: each chunk of coefficients fills the same
/// chunk of every component. At 10⁶ nodes (20·10⁶ entries) it takes 0.12 s on the quiet
/// 2-core machine against 0.24 s sequentially (`BENCHMARKS.md`).
fn split_components<const D: usize>(values: &[Point<D>], outputs: &mut [&mut [f64]]) {
    const CHUNK: usize = 1 << 16;
    let mut chunks: Vec<_> = outputs.iter_mut().map(|o| o.chunks_mut(CHUNK)).collect();
    let work: Vec<(&[Point<D>], Vec<&mut [f64]>)> = values
        .chunks(CHUNK)
        .map(|block| {
            let outputs = chunks.iter_mut().map(|c| c.next().expect("one chunk per block"));
            (block, outputs.collect())
        })
        .collect();
    work.into_par_iter().for_each(|(block, mut outputs)| {
        for (i, a) in block.iter().enumerate() {
            for (k, output) in outputs.iter_mut().enumerate() {
                output[i] = a[k];
            }
        }
    });
}

/// The `n · D` coordinates of `points` as one slice (no copy).
pub fn coordinates<const D: usize>(points: &[Point<D>]) -> &[f64] {
    // SAFETY: `Point<D>` is `repr(C)` over `[[f64; D]; 1]` (see [`flatten`]): `n` points are
    // `n · D` contiguous `f64`s, borrowed for the lifetime of `points`.
    unsafe { std::slice::from_raw_parts(points.as_ptr().cast::<f64>(), points.len() * D) }
}
