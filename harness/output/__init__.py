"""Output: tables and JSON (`report`), figures (`plots`) and videos (`video`)."""
