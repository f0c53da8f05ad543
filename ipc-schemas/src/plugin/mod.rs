//! The plugin contract: the C ABI a plugin library exports (`abi`) and the
//! safe trait and export macro a plugin author uses (`author`).

pub mod abi;
pub mod author;
