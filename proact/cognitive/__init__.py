"""proact.cognitive"""
