//! Lexer (logos), grammar (lalrpop) and the AST with byte spans.

pub mod ast;
