"""Understanding (section 5.2): ingest a book, extract knowledge as pseudocode, aggregate it round by round."""
