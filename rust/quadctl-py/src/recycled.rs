//! The output arrays of `Controller.update`, handed out again once their caller has let go of
//! them.
//!
//! A new numpy array of four doubles is costly to make and free next to the update itself
//! (numpy's object and data allocations, its memory-handler lookup, the dimensions and
//! strides; benches/README.md, round 5). The controller keeps the last two arrays it
//! returned. When one of them is referenced by the controller alone, nobody can see it any
//! more, so the next update writes into it and returns it instead of a new one (CPython
//! reuses a string whose only reference is about to be replaced in the same way, and numpy
//! elides temporaries whose only reference is the expression). Two arrays, so that
//! `u = c.update(...)`, which still holds the previous result while the next update runs, is
//! served too. An array that is still referenced anywhere (a variable, a list, a view, a
//! memoryview, an `out=` argument), that has a weak reference, or that is no longer the
//! contiguous, writeable float64 array of `N` it was made as, is never written again: nothing
//! a caller holds changes. What a caller can tell: a dropped result that is weakly referenced
//! lives on in its slot (until a new array replaces it or the controller goes), and a kept
//! array's `sys.getrefcount` counts the slot.
//!
//! "Referenced by the controller alone" is read from the object's reference count, which
//! means exactly that in CPython only; on another implementation every result is a new array.

use numpy::npyffi;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

use crate::convert::{float64_array, float64_array_type};

/// The two arrays last returned, if any.
pub struct RecycledArrays<const N: usize> {
    slots: [Option<Py<PyAny>>; 2],
    /// The slot a new array replaces next.
    next: usize,
    /// Whether a reference count of one means that nobody else holds the array (CPython).
    recycle: bool,
}

/// Whether the interpreter is CPython, asked once.
static CPYTHON: PyOnceLock<bool> = PyOnceLock::new();

impl<const N: usize> RecycledArrays<N> {
    /// No arrays kept yet.
    pub fn new(py: Python<'_>) -> Self {
        let recycle = *CPYTHON.get_or_init(py, || {
            py.import("sys")
                .and_then(|sys| {
                    sys.getattr("implementation")?
                        .getattr("name")?
                        .extract::<String>()
                })
                .is_ok_and(|name| name == "cpython")
        });
        Self {
            slots: [None, None],
            next: 0,
            recycle,
        }
    }

    /// An array holding `values`: a kept one that nobody else references, or a new one, which
    /// is then kept in place of the older of the two.
    #[inline]
    pub fn array<'py>(
        &mut self,
        py: Python<'py>,
        values: &[f64; N],
    ) -> PyResult<Bound<'py, PyAny>> {
        if !self.recycle {
            return Ok(float64_array(py, values)?.into_any());
        }
        for slot in self.slots.iter().flatten() {
            // SAFETY: the GIL is held; `unshared_data` reads the object's fields only after
            // checking that it is exactly a numpy array of N contiguous, writeable doubles
            // that owns its memory and has no other reference, so that nobody can observe
            // the write (and nothing can run between the check and the write).
            unsafe {
                if let Some(data) = unshared_data::<N>(py, slot.as_ptr()) {
                    core::ptr::copy_nonoverlapping(values.as_ptr(), data, N);
                    return Ok(slot.bind(py).clone());
                }
            }
        }
        let fresh = float64_array(py, values)?.into_any();
        // The array it replaces, if any, lives on with whoever still holds it.
        self.slots[self.next] = Some(fresh.clone().unbind());
        self.next ^= 1;
        Ok(fresh)
    }
}

/// The data pointer of `ptr` if it is a numpy array this module may write into unseen: exactly
/// `numpy.ndarray` (no subclass), referenced once (by the slot that holds it), without weak
/// references, 1-D of `N` native float64 at a stride of 8, owning its C-contiguous, aligned,
/// writeable memory (no base). Anything a caller can have changed before dropping the array
/// (its shape, strides, dtype, flags, data) is checked.
///
/// SAFETY: `ptr` is a live object and the GIL is held.
#[inline(always)]
unsafe fn unshared_data<const N: usize>(
    py: Python<'_>,
    ptr: *mut pyo3::ffi::PyObject,
) -> Option<*mut f64> {
    const FLAGS: i32 = npyffi::flags::NPY_ARRAY_C_CONTIGUOUS
        | npyffi::flags::NPY_ARRAY_OWNDATA
        | npyffi::flags::NPY_ARRAY_ALIGNED
        | npyffi::flags::NPY_ARRAY_WRITEABLE;
    let (array_type, float64) = float64_array_type(py);
    // SAFETY: as the function's; the fields are read as a `PyArrayObject` only once the type
    // is exactly numpy's array type.
    unsafe {
        if pyo3::ffi::Py_REFCNT(ptr) != 1 || pyo3::ffi::Py_TYPE(ptr) as usize != array_type {
            return None;
        }
        let a = &(*(ptr as *const npyffi::PyArrayObject)).fields;
        let usable = a.nd == 1
            && *a.dimensions == N as npyffi::npy_intp
            && *a.strides == 8
            && a.descr as usize == float64
            && a.flags & FLAGS == FLAGS
            && a.base.is_null()
            && a.weakreflist.is_null();
        usable.then_some(a.data as *mut f64)
    }
}
