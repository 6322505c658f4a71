//! Which vertices a shard bakes, how a shard is named on the command line
//! and in a batch system, and its files' names.

use std::fmt;

/// File name extension of a finished shard.
pub(crate) const SHARD_EXTENSION: &str = "ivgshard";
/// File name extension of a checkpoint.
pub(crate) const CHECKPOINT_EXTENSION: &str = "checkpoint";

/// Which part of the vertices a bake computes: shard `index` of `count`
/// (1-based), the vertices `t` with `t mod count = index − 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShardSpec {
    /// K, in `1..=count`.
    pub index: u32,
    /// N ≥ 1.
    pub count: u32,
}

impl fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl ShardSpec {
    /// The whole bake as one shard.
    pub const WHOLE: ShardSpec = ShardSpec { index: 1, count: 1 };

    /// Shard `index` of `count`, checked.
    pub fn new(index: u32, count: u32) -> std::result::Result<ShardSpec, String> {
        if count == 0 || index == 0 || index > count {
            return Err(format!(
                "shard {index}/{count}: expected K/N with 1 ≤ K ≤ N"
            ));
        }
        Ok(ShardSpec { index, count })
    }

    /// Parses `K/N`, or `auto/N` with K from the batch system: a Slurm
    /// array's `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`, so
    /// `--array=0-3` and `--array=1-4` both work; K = ID − MIN + 1) or a
    /// Kubernetes Indexed Job's 0-based `JOB_COMPLETION_INDEX` (K = index + 1).
    /// `env` reads a variable (`std::env::var(..).ok()` in the CLI).
    pub fn parse(
        text: &str,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> std::result::Result<ShardSpec, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}`: expected K/N (e.g. 2/8) or auto/N"))?;
        let n: u32 = n
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: N must be a positive whole number"))?;
        if k.trim() != "auto" {
            let k: u32 = k
                .trim()
                .parse()
                .map_err(|_| format!("`{text}`: K must be a whole number or `auto`"))?;
            return ShardSpec::new(k, n);
        }
        let number = |name: &str| -> std::result::Result<Option<i64>, String> {
            match env(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| format!("{name}=`{v}` is not a whole number")),
            }
        };
        let (k, from) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            (
                id - min + 1,
                "SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN + 1",
            )
        } else if let Some(i) = number("JOB_COMPLETION_INDEX")? {
            (i + 1, "JOB_COMPLETION_INDEX + 1")
        } else {
            return Err(format!(
                "`{text}`: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set \
                 (run in a Slurm job array or a Kubernetes Indexed Job, or give K/N)"
            ));
        };
        u32::try_from(k)
            .ok()
            .and_then(|k| ShardSpec::new(k, n).ok())
            .ok_or_else(|| {
                format!("`{text}`: {from} = {k} is not in 1..={n}; the job must have {n} tasks")
            })
    }

    /// Whether vertex number `t` is in this shard.
    pub fn owns(&self, t: u64) -> bool {
        t % u64::from(self.count) == u64::from(self.index - 1)
    }

    /// This shard's vertex numbers of `total`, increasing.
    pub fn vertices(&self, total: u64) -> impl Iterator<Item = u64> + use<> {
        (u64::from(self.index - 1)..total).step_by(self.count as usize)
    }

    /// How many of `total` vertices this shard has.
    pub fn vertex_count(&self, total: u64) -> u64 {
        let first = u64::from(self.index - 1);
        if total <= first {
            0
        } else {
            (total - first).div_ceil(u64::from(self.count))
        }
    }

    /// `shard-K-of-N.ivgshard`, the finished shard's file name.
    pub fn file_name(&self) -> String {
        format!("shard-{}-of-{}.{SHARD_EXTENSION}", self.index, self.count)
    }

    /// `shard-K-of-N.checkpoint`, the running shard's checkpoint name.
    pub fn checkpoint_name(&self) -> String {
        format!(
            "shard-{}-of-{}.{CHECKPOINT_EXTENSION}",
            self.index, self.count
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn env_of<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn shard_specs_parse_from_text_and_batch_variables() {
        let none = env_of(&[]);
        assert_eq!(
            ShardSpec::parse("2/4", &none),
            Ok(ShardSpec { index: 2, count: 4 })
        );
        for bad in ["0/4", "5/4", "a/4", "2/0", "2", "2/x"] {
            assert!(ShardSpec::parse(bad, &none).is_err(), "{bad}");
        }
        let e = ShardSpec::parse("auto/4", &none).unwrap_err();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"),
            "{e}"
        );
        // Slurm arrays 1-4 and 0-3 both map to K = 1..=4.
        let slurm = env_of(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1")]);
        assert_eq!(ShardSpec::parse("auto/4", &slurm).unwrap().index, 3);
        let slurm0 = env_of(&[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "0")]);
        assert_eq!(ShardSpec::parse("auto/4", &slurm0).unwrap().index, 1);
        let k8s = env_of(&[("JOB_COMPLETION_INDEX", "3")]);
        assert_eq!(
            ShardSpec::parse("auto/4", &k8s),
            Ok(ShardSpec { index: 4, count: 4 })
        );
        let e = ShardSpec::parse("auto/3", &k8s).unwrap_err();
        assert!(
            e.contains("JOB_COMPLETION_INDEX + 1 = 4") && e.contains("3 tasks"),
            "{e}"
        );
        let junk = env_of(&[("JOB_COMPLETION_INDEX", "x")]);
        assert!(
            ShardSpec::parse("auto/3", &junk)
                .unwrap_err()
                .contains("`x`")
        );
    }

    #[test]
    fn shards_partition_the_vertices_interleaved() {
        for total in 0..40u64 {
            for n in 1..7 {
                let mut seen = vec![0u32; total as usize];
                for k in 1..=n {
                    let s = ShardSpec::new(k, n).unwrap();
                    let v: Vec<u64> = s.vertices(total).collect();
                    assert_eq!(v.len() as u64, s.vertex_count(total), "{s} of {total}");
                    for t in v {
                        assert!(s.owns(t));
                        seen[t as usize] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "{n} shards of {total}");
            }
        }
    }
}
