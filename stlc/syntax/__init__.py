"""Syntax of the spec language: the AST, the parser (text -> AST) and the printer (AST -> text)."""
