"""proact.cognitive.llm"""
