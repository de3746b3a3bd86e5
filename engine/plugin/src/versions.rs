//! The one place that dispatches on a component's interface version. Every kind's adapter
//! (`wasm.rs`) holds an [`AnyVersion`] of its world's bindings and calls into it through
//! [`each_version!`], so supporting a new version means a variant here, its arm in
//! [`AnyVersion::instantiate`] and in the macro, and its bindings (`bindings.rs`, linked in
//! `host`), not an edit of every call of every kind.

use std::sync::Arc;

use wasmtime::component::ResourceAny;

use crate::error::PluginError;
use crate::host::{Grants, HostContext, PluginHost, Sandboxed, WorldBinding};
use crate::manifest::InterfaceVersion;
use crate::registry::PluginEntry;

/// A component instantiated from the bindings of the interface version it was built for:
/// `V1`, `V2` and `V3` are one world's bindings of 0.1, 0.2 and 0.3.
pub(crate) enum AnyVersion<V1: WorldBinding, V2: WorldBinding, V3: WorldBinding> {
    /// Built against `l2d2:plugin@0.1.*`.
    V0_1(Sandboxed<V1>),
    /// Built against `l2d2:plugin@0.2.*`.
    V0_2(Sandboxed<V2>),
    /// Built against `l2d2:plugin@0.3.*` (the current version).
    V0_3(Sandboxed<V3>),
}

/// Runs an expression on whichever version's sandbox `$world` holds (`$sb` names it).
///
/// `each_version!(world, |sb| expr)` runs the same code for every version (the bindings of
/// each version have the same method names; the types differ and are inferred per arm).
/// `each_version!(world, |sb| v0_1 => a, since_v0_2 => b)` runs `a` on 0.1 and `b` on the
/// later versions, for the calls 0.2 changed: every export returns a `result` since 0.2 (0.1
/// returned plain values) and resources are made by a fallible `create` (0.1: a constructor).
macro_rules! each_version {
    ($world:expr, |$sb:ident| v0_1 => $first:expr, since_v0_2 => $later:expr $(,)?) => {
        match $world {
            $crate::versions::AnyVersion::V0_1($sb) => $first,
            $crate::versions::AnyVersion::V0_2($sb) => $later,
            $crate::versions::AnyVersion::V0_3($sb) => $later,
        }
    };
    ($world:expr, |$sb:ident| $body:expr) => {
        each_version!($world, |$sb| v0_1 => $body, since_v0_2 => $body)
    };
}
pub(crate) use each_version;

impl<V1: WorldBinding, V2: WorldBinding, V3: WorldBinding> AnyVersion<V1, V2, V3> {
    /// Instantiates a plugin with the bindings of the version its component was built for.
    pub fn instantiate(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        Ok(match host.version(entry)? {
            InterfaceVersion::V0_1 => Self::V0_1(host.instantiate(entry, ctx, grants)?),
            InterfaceVersion::V0_2 => Self::V0_2(host.instantiate(entry, ctx, grants)?),
            InterfaceVersion::V0_3 => Self::V0_3(host.instantiate(entry, ctx, grants)?),
        })
    }

    /// Whether the last call failed (its instance, and every resource it held, is gone).
    pub fn was_reset(&self) -> bool {
        each_version!(self, |sb| sb.was_reset())
    }

    /// Drops a resource the live instance made (`rule`, `method`); a reset instance has
    /// already lost it, so there is nothing to drop.
    pub fn drop_resource(&mut self, resource: ResourceAny) -> Result<(), PluginError> {
        if self.was_reset() {
            return Ok(());
        }
        each_version!(self, |sb| sb.call("drop", false, |_, s| resource.resource_drop(s)))
    }
}
