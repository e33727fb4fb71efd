//! The bounds an experiment file must keep: grid sizes and names.

/// The most values one grid axis may have. Grid values are held in memory and every one is
/// validated at plan time, so a typo such as `linspace = [0, 1, 1e12]` must be an error, not an
/// allocation; a million values is far beyond any grid a study can fill with replicates.
pub const MAX_GRID_VALUES: u64 = 1_000_000;

/// The longest experiment name, in bytes.
pub const MAX_NAME_LEN: usize = 100;

/// Whether `name` can be an experiment's name: it becomes the default output directory
/// `out/<name>`, so it must be one path component of safe characters (letters, digits, `.`,
/// `_`, `-`, starting with a letter or digit), never `..`, `/` or an absolute path.
pub fn check_name(name: &str) -> Result<(), String> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-');
    if name.is_empty() {
        return Err("must not be empty".into());
    }
    if name.len() > MAX_NAME_LEN {
        return Err(format!(
            "is {} bytes long; at most {MAX_NAME_LEN}",
            name.len()
        ));
    }
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric()) || !name.chars().all(ok_char) {
        return Err(format!(
            "\"{name}\" is not allowed: the name becomes the directory out/<name>, so use letters, digits, '.', '_' and '-', starting with a letter or digit (e.g. \"delay-sweep\")"
        ));
    }
    Ok(())
}
