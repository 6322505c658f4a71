//! Detail structures built from a full scan over its simplified mesh
//! (Pacanowski et al. 2008, §4). This first part holds what both structures
//! stand on: the normal transfer from the full mesh ([`transfer`]) over a
//! BVH of its triangles ([`index`]), the checked simplified surface and its
//! samples ([`surface`]), octahedral normal encoding ([`octahedral`]) and
//! angular-error statistics ([`measure`]).

pub mod error;
pub mod index;
pub mod measure;
pub mod octahedral;
pub mod surface;
pub mod transfer;

pub use error::{ApoError, Result};
pub use measure::{AngularError, angle_deg};
pub use surface::{Rng, Surface};
pub use transfer::{Transfer, TransferMethod, TransferParams};
