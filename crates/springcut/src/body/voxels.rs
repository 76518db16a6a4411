//! Mesh bodies' voxelizations, made once per shape and spacing and shared. Voxelizing is the
//! expensive part of building a mesh body, and its lattice is asked for often (validation, the
//! layout, the stability bounds, the app's panels every frame).
//!
//! The cache is keyed by the shape's allocation (the `Arc<MeshShape>` that bodies cloned from one
//! another share) and the spacing's bits. Each entry holds a `Weak` to its shape, and while it
//! does, that allocation can neither be freed and reused for another shape nor changed in place
//! (`Arc::get_mut` refuses, `Arc::make_mut` moves the value out): a pointer that matches is the
//! same, unchanged mesh. A hit is an `Arc` clone. Entries of dropped shapes go at the next call.

use std::sync::{Arc, Mutex, MutexGuard, Weak};

use super::MeshShape;
use crate::error::Error;
use crate::mesh::{Voxelization, voxelize};

/// Spacings kept per shape, the most recent: a body's own and one more (a spacing search, or
/// the app's spacing being changed, tries others).
const PER_SHAPE: usize = 2;

/// One voxelization made.
struct Entry {
    shape: Weak<MeshShape>,
    spacing: u32,
    voxels: Arc<Voxelization>,
}

/// Every shape's voxelizations, least recently used first.
static CACHE: Mutex<Vec<Entry>> = Mutex::new(Vec::new());

/// `shape` voxelized at spacing `p`, made the first time it is asked for.
pub(super) fn voxelized(shape: &Arc<MeshShape>, p: f32) -> Result<Arc<Voxelization>, Error> {
    let spacing = p.to_bits();
    if let Some(voxels) = lookup(shape, spacing) {
        return Ok(voxels);
    }
    // Made outside the lock, so that bodies voxelize in parallel; two callers that miss together
    // both voxelize and the first one's stays.
    let voxels = Arc::new(voxelize(&shape.mesh, p, &shape.name)?);
    let mut entries = entries();
    if let Some(at) = position(&entries, shape, spacing) {
        return Ok(entries[at].voxels.clone());
    }
    entries.push(Entry { shape: Arc::downgrade(shape), spacing, voxels: voxels.clone() });
    let mine = entries.iter().filter(|e| same_shape(e, shape)).count();
    if mine > PER_SHAPE {
        let oldest = entries.iter().position(|e| same_shape(e, shape)).expect("counted above");
        entries.remove(oldest);
    }
    Ok(voxels)
}

/// The cached voxelization, marked as the most recently used.
fn lookup(shape: &Arc<MeshShape>, spacing: u32) -> Option<Arc<Voxelization>> {
    let mut entries = entries();
    let at = position(&entries, shape, spacing)?;
    let entry = entries.remove(at);
    let voxels = entry.voxels.clone();
    entries.push(entry);
    Some(voxels)
}

/// The cache, without the entries of shapes no body holds any more.
fn entries() -> MutexGuard<'static, Vec<Entry>> {
    // The entries are whole after any panic (each change is one push or remove).
    let mut entries = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    entries.retain(|e| e.shape.strong_count() > 0);
    entries
}

fn position(entries: &[Entry], shape: &Arc<MeshShape>, spacing: u32) -> Option<usize> {
    entries.iter().position(|e| same_shape(e, shape) && e.spacing == spacing)
}

fn same_shape(entry: &Entry, shape: &Arc<MeshShape>) -> bool {
    std::ptr::eq(entry.shape.as_ptr(), Arc::as_ptr(shape))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyDesc;

    fn ball() -> BodyDesc {
        BodyDesc::from_mesh(&crate::mesh::TriMesh::uv_sphere(0.5, 12, 8), "ball", 1.0, 0.1).unwrap()
    }

    #[test]
    fn a_body_and_its_clones_share_one_voxelization() {
        let body = ball();
        let first = body.voxelization().unwrap().unwrap();
        assert!(Arc::ptr_eq(&first, &body.voxelization().unwrap().unwrap()), "voxelized again");
        assert!(Arc::ptr_eq(&first, &body.clone().voxelization().unwrap().unwrap()), "a clone voxelized again");
        // Another shape of the same mesh is made apart, and alike.
        let other = ball().voxelization().unwrap().unwrap();
        assert!(!Arc::ptr_eq(&first, &other));
        assert_eq!(first.lattice.len(), other.lattice.len());
    }

    #[test]
    fn each_spacing_is_its_own_and_a_shape_keeps_its_latest() {
        let body = ball();
        let coarse = body.clone().voxelization().unwrap().unwrap();
        let mut fine = body.clone();
        fine.spacing = 0.05;
        let fine_voxels = fine.voxelization().unwrap().unwrap();
        assert!(fine_voxels.lattice.len() > coarse.lattice.len());
        assert!(Arc::ptr_eq(&coarse, &body.voxelization().unwrap().unwrap()));
        let shape = body.mesh.clone().unwrap();
        let mut third = body.clone();
        third.spacing = 0.2;
        third.voxelization().unwrap();
        let kept = entries().iter().filter(|e| same_shape(e, &shape)).count();
        assert_eq!(kept, PER_SHAPE);
    }

    #[test]
    fn a_dropped_shape_leaves_the_cache() {
        let body = ball();
        body.voxelization().unwrap();
        let weak = Arc::downgrade(body.mesh.as_ref().unwrap());
        drop(body);
        assert!(entries().iter().all(|e| !std::ptr::eq(e.shape.as_ptr(), weak.as_ptr())));
    }
}
