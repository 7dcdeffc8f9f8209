//! Native dialogs (through `rfd`), behind one function type so that the app asks for a
//! folder the same way whoever answers: the user in a native window, or a test.

use std::path::{Path, PathBuf};

/// Asks for a folder, starting in the given one; `None` when the user cancels.
pub type FolderDialog = Box<dyn FnMut(Option<&Path>) -> Option<PathBuf>>;

/// Asks for a file, starting in the given folder; `None` when the user cancels.
pub type FileDialog = Box<dyn FnMut(Option<&Path>) -> Option<PathBuf>>;

/// The native dialog for a JSON file (a detection file, COCO results).
pub fn native_json_dialog() -> FileDialog {
    Box::new(|start| {
        let mut dialog = rfd::FileDialog::new().add_filter("JSON", &["json"]);
        if let Some(dir) = start {
            dialog = dialog.set_directory(dir);
        }
        dialog.pick_file()
    })
}

/// The native folder dialog.
pub fn native_folder_dialog() -> FolderDialog {
    Box::new(|start| {
        let mut dialog = rfd::FileDialog::new();
        if let Some(dir) = start {
            dialog = dialog.set_directory(dir);
        }
        dialog.pick_folder()
    })
}
