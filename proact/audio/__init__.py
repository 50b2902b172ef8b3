"""proact.audio"""
