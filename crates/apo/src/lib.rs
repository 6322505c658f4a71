//! Detail structures built from a full scan over its simplified mesh: an
//! appearance-preserving octree (APO) normal texture and a triangle-packed
//! normal atlas (Pacanowski et al. 2008, §4). Not built yet: this crate has no
//! API until the detail issue lands, so nothing can call into a stand-in.
